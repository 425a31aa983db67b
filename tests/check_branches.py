#!/usr/bin/env python3
"""Reads a continuation sweep's dataset (docs/model.md §7e) as an analyst would and checks the
hysteresis it shows.

    python3 tests/check_branches.py DATASET_DIR

- DuckDB and polars read the same rows: every point once per branch (`up`, `down`), the
  `path`, `jump` and Floquet columns typed as the README says;
- each branch's rows are in the order it followed its speeds (up rising, down falling);
- at some speed both branches are `ok` on different orbits: their mesh force amplitudes
  differ by more than 30 %, far beyond their steady_error, and their contact-loss fractions
  say which one rattles; at least one row is a jump;
- every `ok` or `unstable` row has its Floquet verdict, and `unstable` ones lie outside the
  unit circle.
"""
import sys
from pathlib import Path

import duckdb
import polars as pl


def main(d: str) -> None:
    d = Path(d)
    parts = str(d / "points" / "*.parquet")
    df = pl.read_parquet(parts)
    n = duckdb.sql(f"select count(*) from read_parquet('{parts}')").fetchall()[0][0]
    assert n == df.height, (n, df.height)
    points = df["point_id"].n_unique()
    assert df.height == 2 * points, (df.height, points)
    assert df.schema["jump"] == pl.Boolean and df.schema["path"] == pl.UInt64
    assert df.schema["poincare_dtheta_p_rad_s"] == pl.List(pl.Float64)
    for branch, rising in (("up", True), ("down", False)):
        speeds = df.filter(pl.col("branch") == branch)["speed_rpm"].to_list()
        assert len(speeds) == points and speeds == sorted(speeds, reverse=not rising), branch
    ok = df.filter(pl.col("status") == "ok")
    pairs = ok.filter(pl.col("branch") == "up").join(
        ok.filter(pl.col("branch") == "down"), on="point_id", suffix="_down")
    ratio = pairs["mesh_force_amp_n_down"] / pairs["mesh_force_amp_n"]
    apart = pairs.filter((ratio - 1).abs() > 0.3)
    assert apart.height >= 1, pairs.select("speed_rpm", "mesh_force_amp_n", "mesh_force_amp_n_down")
    for r in apart.iter_rows(named=True):
        gap = abs(r["mesh_force_amp_n_down"] - r["mesh_force_amp_n"]) / r["mesh_force_amp_n"]
        assert gap > 1e4 * (r["steady_error"] + r["steady_error_down"]), r
        assert (r["contact_loss_frac"] == 0) != (r["contact_loss_frac_down"] == 0), r
    assert df["jump"].sum() >= 1
    orbits = df.filter(pl.col("status").is_in(["ok", "unstable"]) & (pl.col("period_multiple") == 1))
    assert orbits["floquet_max_abs"].null_count() == 0, "an orbit without its multipliers"
    unstable = df.filter(pl.col("status") == "unstable")
    assert (unstable["floquet_max_abs"] > 1).all()
    speeds = ", ".join(f"{s:g}" for s in apart["speed_rpm"].to_list())
    print(f"continuation {d}: {points} points on two branches; coexisting orbits at {speeds} rpm "
          f"(down/up mesh force {ratio.max():.2f}); {df['jump'].sum()} jumps, "
          f"{unstable.height} unstable orbits")


if __name__ == "__main__":
    main(sys.argv[1])
