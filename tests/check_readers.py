#!/usr/bin/env python3
"""Every reader an analyst reaches for opens a result folder's rows as one table.

    python3 tests/check_readers.py RESULT_DIR [RESULT_DIR ...]

RESULT_DIR is a `sweep run` folder (sharded or not, with or without `sweep sensitivity`,
figures and a report beside the rows) or a `sweep optimize` folder. Its rows are
`RESULT_DIR/points/*.parquet`; each one-liner of the README's "Loading the results" runs on
it, as written there:

    pandas.read_parquet("DIR/points")
    polars.read_parquet("DIR/points")
    pyarrow.dataset.dataset("DIR/points")
    polars.scan_parquet("DIR/points/*.parquet")
    pyarrow.dataset.dataset(glob("DIR/points/*.parquet"))
    duckdb.sql("SELECT * FROM read_parquet('DIR/points')")

and each must give the same rows and columns: as many rows as the run says it made
(`summary.json`'s points, or population × generations of `best.json`), the same column
names in the same order, the same values. Every part carries the resolved configuration and
the engine version in its key-value metadata, so a part copied alone still says what it is;
every float column carries its unit.
"""
import glob
import json
import sys
from pathlib import Path

import duckdb
import pandas as pd
import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq


def expected_rows(d: Path) -> tuple[int, list[str]]:
    """Rows the run made, and the columns that order them."""
    if (d / "best.json").is_file():
        best = json.loads((d / "best.json").read_text())
        return best["config"]["population"] * best["generations"], ["generation", "candidate"]
    if (d / "summary.json").is_file():
        return json.loads((d / "summary.json").read_text())["points"], ["point_id"]
    shards = sorted(d.glob("summary-shard-*.json"))
    assert shards, f"{d}: no summary.json, summary-shard-*.json or best.json"
    return sum(json.loads(p.read_text())["points"] for p in shards), ["point_id"]


def main(d: Path) -> None:
    points = d / "points"
    rows, key = expected_rows(d)
    others = [p.name for p in points.iterdir() if not p.name.endswith(".parquet")]
    assert others in ([], ["_SUCCESS"]), f"{points} holds more than its parts: {others}"
    if others:
        assert (points / "_SUCCESS").stat().st_size == 0

    tables = {
        "pandas.read_parquet(DIR/points)": pl.from_pandas(pd.read_parquet(str(points))),
        "polars.read_parquet(DIR/points)": pl.read_parquet(str(points)),
        "pyarrow.dataset.dataset(DIR/points)": pl.from_arrow(ds.dataset(str(points)).to_table()),
        "polars.scan_parquet(DIR/points/*.parquet)":
            pl.scan_parquet(str(points / "*.parquet")).collect(),
        "pyarrow.dataset.dataset(glob(DIR/points/*.parquet))":
            pl.from_arrow(ds.dataset(sorted(glob.glob(str(points / "*.parquet")))).to_table()),
        "duckdb read_parquet('DIR/points')":
            duckdb.sql(f"SELECT * FROM read_parquet('{points}')").pl(),
    }
    reference = None
    for how, t in tables.items():
        assert t.height == rows, f"{how}: {t.height} rows, the run made {rows}"
        t = t.sort(key)
        if reference is None:
            reference = t
            continue
        assert t.columns == reference.columns, f"{how}: columns {t.columns}"
        for c in t.columns:
            a, b = t[c], reference[c]
            if a.dtype != b.dtype:  # pandas' round trip may widen; the values must agree
                a, b = a.cast(pl.String), b.cast(pl.String)
            assert a.equals(b), f"{how}: column {c} differs"

    for part in sorted(points.glob("*.parquet")):
        meta = pq.read_metadata(part).metadata or {}
        for k in (b"drivesweep.config", b"drivesweep.engine_version"):
            assert k in meta, f"{part.name} alone does not say what it is: no {k.decode()}"
        for f in pq.read_schema(part):
            if str(f.type) == "double":
                assert f.metadata and b"unit" in f.metadata, f"{part.name}: {f.name} has no unit"
    print(f"{d}: {rows} rows × {len(reference.columns)} columns, the same through "
          f"{len(tables)} readers")


if __name__ == "__main__":
    for a in sys.argv[1:]:
        main(Path(a))
