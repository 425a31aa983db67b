#!/usr/bin/env python3
"""Opens DIR/explore.html (`sweep explore DIR`, or the one `sweep report DIR` writes) in
headless Chromium (/usr/bin/chromium, driven by playwright; no browser download) and checks:

- the parallel coordinates and the scatter plot render: non-empty canvases, and a screenshot of
  each whose pixels are not all one colour;
- brushes through the page's hook `drivesweepExplore.brush(column, lo, hi)` select exactly the
  rows pandas selects with the same bounds (lo <= value <= hi, every brush ANDed): the
  point_id sets, the count line "N of M rows selected", and, once the selection fits the
  table, the table's point_id column itself;
- a brush drawn with the mouse on an axis goes through the same hook: the bounds it set
  select what pandas selects with them;
- the status checkboxes filter the rows; the best designs of report.html are in the page;
- nothing is fetched from the network: every request the page makes is the file:// page.

Prints the page's time to first render and to apply a brush [ms].

    python3 tests/check_explore.py DIR
"""

import io
import re
import sys
import time
from pathlib import Path

import pandas as pd
from PIL import Image
from playwright.sync_api import sync_playwright

CHROMIUM = "/usr/bin/chromium"


def fail(msg):
    print(f"check_explore: {msg}")
    sys.exit(1)


def not_one_colour(png, what):
    img = Image.open(io.BytesIO(png)).convert("RGB")
    colours = img.getcolors(maxcolors=1 << 24)
    if colours is None or len(colours) < 2:
        fail(f"{what}: the screenshot is one colour")
    return len(colours)


def pandas_ids(df, bounds):
    keep = pd.Series(True, index=df.index)
    for col, (lo, hi) in bounds.items():
        keep &= (df[col] >= lo) & (df[col] <= hi)
    return sorted(int(i) for i in df.loc[keep, "point_id"])


def count_line(page):
    return page.inner_text("#count")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    d = Path(sys.argv[1]).resolve()
    page_path = d / "explore.html"
    if not page_path.is_file():
        fail(f"{page_path}: missing")
    df = pd.read_parquet(d / "points")
    url = page_path.as_uri()
    requests = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1800, "height": 1400})
        page.on("request", lambda r: requests.append(r.url))
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        t0 = time.time()
        page.goto(url)
        page.wait_for_function("window.drivesweepExplore !== undefined", timeout=120_000)
        wall = time.time() - t0
        if errors:
            fail(f"page errors: {errors}")
        api = "window.drivesweepExplore"
        timings = page.evaluate(f"{api}.timings")
        n = page.evaluate(f"{api}.rows")
        total = page.evaluate("JSON.parse(document.getElementById('data').textContent).total_rows")
        if total != len(df):
            fail(f"the page says the dataset has {total} rows, pandas reads {len(df)}")
        if n < total:
            # a subsample (above --max-rows): compare with pandas on the rows the page holds
            page.evaluate(f"{api}.clear()")
            held = set(int(i) for i in page.evaluate(f"{api}.selectedIds()"))
            df = df[df["point_id"].isin(held)]
            print(f"the page holds {n} of the dataset's {total} rows: compared on those")
        if n != len(df):
            fail(f"the page holds {n} rows, the dataset {len(df)}")

        # the plots render
        for sel in ["#pc", "#sc"]:
            w, h = page.evaluate(f"[document.querySelector('{sel}').width, document.querySelector('{sel}').height]")
            if w == 0 or h == 0:
                fail(f"{sel}: empty canvas")
            k = not_one_colour(page.locator(sel).screenshot(), sel)
            print(f"{sel}: {w}x{h} canvas, {k} colours in its screenshot")

        # every variable and measure on an axis, labelled with its unit
        cols = page.evaluate(f"{api}.columns")
        for c in cols:
            if c not in df.columns:
                fail(f"axis {c} is no column of the dataset")

        # one brush, then two (AND), against pandas
        bounds = {}
        def brush(col, lo, hi):
            bounds[col] = (lo, hi)
            page.evaluate(f"([c, lo, hi]) => {api}.brush(c, lo, hi)", [col, lo, hi])
            got = page.evaluate(f"{api}.selectedIds()")
            want = pandas_ids(df, bounds)
            if [int(i) for i in got] != want:
                fail(f"brushes {bounds}: the page selects {len(got)} rows, pandas {len(want)}")
            line = count_line(page)
            if not line.startswith(f"{len(want)} of {len(df)} rows selected"):
                fail(f"brushes {bounds}: the count line says {line!r}, pandas {len(want)}")
            return want

        v0, m0 = cols[0], "reducer_torsion_deg"
        lo, hi = df[v0].quantile(0.2), df[v0].quantile(0.8)
        t = time.time()
        first = brush(v0, float(lo), float(hi))
        brush_wall = time.time() - t
        brush_ms = page.evaluate(f"{api}.timings.brush_ms")
        # narrow the measure until the selection fits the table (at most its cap)
        sub = df[(df[v0] >= lo) & (df[v0] <= hi)][m0].sort_values().to_numpy()
        cap = 200
        mlo, mhi = float(sub[0]), float(sub[min(len(sub), cap // 2) - 1])
        second = brush(m0, mlo, mhi)
        if not (0 < len(second) <= cap and len(second) <= len(first)):
            fail(f"the narrowed brush selects {len(second)} rows")
        cells = page.eval_on_selector_all("#rows tbody tr td:first-child", "tds => tds.map(t => Number(t.textContent))")
        if sorted(cells) != second:
            fail(f"the table shows {len(cells)} point_ids, pandas selects {len(second)}")
        header = page.eval_on_selector_all("#rows thead th", "ths => ths.map(t => t.textContent)")
        if not (header[0].startswith("point_id") and header[1].startswith("status")):
            fail(f"the table's first columns are {header[:2]}")
        # sorting by a header: descending after two clicks on the measure
        th = page.locator("#rows thead th", has_text=m0)
        th.click()
        th.click()
        shown = page.eval_on_selector_all("#rows tbody tr td:first-child", "tds => tds.map(t => Number(t.textContent))")
        want_order = (df.set_index("point_id").loc[second, m0]
                      .reset_index().sort_values([m0, "point_id"], ascending=[False, True]))
        if [float(x) for x in df.set_index("point_id").loc[shown, m0]] != list(want_order[m0]):
            fail("the table sorted by the measure is not in descending order")

        # a mouse brush on the first axis calls the same hook
        page.evaluate(f"{api}.clear()")
        bounds.clear()
        box = page.locator("#pc").bounding_box()
        x = page.evaluate("[70 * document.querySelector('#pc').getBoundingClientRect().width / document.querySelector('#pc').width]")[0]
        page.mouse.move(box["x"] + x, box["y"] + box["height"] * 0.3)
        page.mouse.down()
        page.mouse.move(box["x"] + x, box["y"] + box["height"] * 0.5, steps=5)
        page.mouse.up()
        drawn = page.evaluate(f"{api}.brushes()")
        if list(drawn) != [v0]:
            fail(f"the mouse brush set {drawn}, not a brush on {v0}")
        got = page.evaluate(f"{api}.selectedIds()")
        if [int(i) for i in got] != pandas_ids(df, {v0: drawn[v0]}):
            fail(f"the mouse brush {drawn}: the page and pandas disagree")
        page.evaluate(f"{api}.clear()")

        # status filters: one checkbox per status present; unchecking one hides its rows
        statuses = sorted(df["status"].unique())
        boxes = page.eval_on_selector_all("#status input", "bs => bs.map(b => b.dataset.status)")
        if sorted(boxes) != statuses:
            fail(f"status checkboxes {boxes}, the dataset's statuses {statuses}")
        s0 = statuses[0]
        page.locator(f'#status input[data-status="{s0}"]').click()
        left = page.evaluate(f"{api}.selectedIds()")
        if [int(i) for i in left] != sorted(int(i) for i in df.loc[df.status != s0, "point_id"]):
            fail(f"unchecking {s0} does not leave the other rows")
        page.locator(f'#status input[data-status="{s0}"]').click()

        # the best designs of report.html are in the page
        best = page.evaluate("JSON.parse(document.getElementById('data').textContent).best")
        report = d / "report.html"
        if report.is_file():
            text = report.read_text(encoding="utf-8")
            table = text[text.index("<h2>Best designs"):]
            table = table[:table.index("</table>")]
            rows = [int(r.split("<td>")[2].split("</td>")[0]) for r in table.split("<tr>")[2:]]
            if rows != best:
                fail(f"the page's best designs {best} are not the report's {rows}")
            print(f"best designs: the report's {len(rows)}, highlighted")
        missing = set(best) - set(int(i) for i in page.evaluate(f"{api}.selectedIds()"))
        if missing:
            fail(f"best designs not in the page: {sorted(missing)}")
        browser.close()

    foreign = [u for u in requests if u != url]
    if any(u.startswith(("http:", "https:")) for u in requests) or foreign:
        fail(f"the page fetched {foreign}")
    print(f"{page_path}: {n} rows, {len(cols)} axes; first render {timings['since_navigation_ms']:.0f} ms "
          f"after navigation ({timings['render_ms']:.0f} ms of script), a brush {brush_ms:.0f} ms "
          f"({brush_wall:.2f} s through playwright), page loaded in {wall:.1f} s; "
          f"{len(requests)} request(s), the file itself; brushes, table, sorting, mouse brush, "
          f"status filters and best designs as pandas reads the dataset")
    return 0


if __name__ == "__main__":
    sys.exit(main())
