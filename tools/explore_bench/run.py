"""Time to first render and to apply a brush [ms] of explore pages in headless Chromium
(/usr/bin/chromium through playwright): the page's own (an explore.html, through
drivesweepExplore) or a candidate of tools/explore_bench/make.py (through `bench`). Render:
performance.now() since navigation when drawn; brush: the mean of two scripted brushes
(flywheel_inertia_kgm2 0.15-0.25, then the seventh axis, reducer_torsion_deg, over all its
range), from the call to the next frame. EXTRA="--flags" adds Chromium flags.

    python3 tools/explore_bench/run.py PAGE.html...
"""
import sys, json, time
from playwright.sync_api import sync_playwright
import os
ARGS = ["--no-sandbox"] + (os.environ.get("EXTRA","").split() )
def measure(path, own):
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        pg = b.new_page(viewport={"width": 1700, "height": 1400})
        errs = []; pg.on("console", lambda m: errs.append(m.text) if m.type == "error" else None)
        pg.on("pageerror", lambda e: errs.append(str(e)))
        t = time.time(); pg.goto("file://" + path, timeout=300000)
        if own:
            pg.wait_for_function("window.drivesweepExplore !== undefined", timeout=300000)
            render = pg.evaluate("new Promise(r => requestAnimationFrame(() => setTimeout(() => r(performance.now()), 0)))")
            k = pg.evaluate("drivesweepExplore.columns.indexOf('reducer_torsion_deg')")
            brush = pg.evaluate("""async () => { const api = drivesweepExplore; const c = api.columns[%d];
               const t = performance.now(); api.brush('flywheel_inertia_kgm2', 0.15, 0.25); api.brush('reducer_torsion_deg', -1e9, 1e9);
               await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0))); return (performance.now() - t) / 2; }""" % k)
        else:
            pg.wait_for_function("window.bench && window.bench.ready", timeout=300000, polling=100)
            render = pg.evaluate("bench.render_ms")
            brush = pg.evaluate("async () => { const a = await bench.brush(0, 0.15, 0.25); const b = await bench.brush(6, -1e9, 1e9); return (a + b) / 2; }")
        print(f"{path}: first render {render:.0f} ms, brush {brush:.0f} ms", flush=True)
        try:
            pg.screenshot(path=path + ".png", timeout=60000)
        except Exception as e:
            print("screenshot failed", e)
        b.close()
        return render, brush, errs, time.time() - t
for path in sys.argv[1:]:
    r, bms, errs, wall = measure(path, "explore.html" in path)
    print(f"{path}: first render {r:.0f} ms after navigation, brush {bms:.0f} ms, wall {wall:.1f} s, errors {errs[:2]}", flush=True)
