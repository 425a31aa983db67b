"""A notebook's worth of drivesweep, as plain Python: a sweep run and loaded with polars, a main
effect drawn with matplotlib, the best designs simulated again with `simulate_batch`.

    python3 examples/notebook.py [OUT_DIR] [--data DIR]

OUT_DIR (default: a fresh temporary folder) receives the sweep's dataset (`OUT_DIR/paper-factorial`)
and the figure `OUT_DIR/main-effect-axis_offset_mm.png`. `--data DIR` loads the main job's
dataset where it already is (`results/paper-factorial` after the README's first command)
instead of running the 5,625 designs again.
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; the figure goes to a file
import matplotlib.pyplot as plt
import numpy as np
import polars as pl
import yaml

import drivesweep

ROOT = Path(__file__).resolve().parent.parent


def main(out: Path, data: Path | None = None) -> None:
    # 1. The paper's factorial (5,625 designs) through the engine, as `sweep run` does it (or
    #    the dataset that run already wrote).
    if data is None:
        data = out / "paper-factorial"
        result = drivesweep.run(ROOT / "sweeps" / "paper-factorial.yaml", out=data, overwrite=True)
        summary = result["summary"]  # what summary.json holds
    else:
        summary = json.loads((data / "summary.json").read_text())
    print(f"{summary['points']} designs, {summary['ok']} ok, in {summary['wall_time_s']:.1f} s")

    # 2. Loaded lazily with polars: the rows of the ok designs.
    lf = drivesweep.load(data).filter(pl.col("status") == "ok")
    # what was varied, and everything held fixed, from the dataset's resolved configuration
    resolved = yaml.safe_load((data / "sweep.yaml").read_text())
    variables = [v["name"] for v in resolved["variables"]]
    fixed = {k: float(v) for k, v in {**resolved["base"], **resolved["simulation"]}.items()}

    # 3. A main effect: the mean planar vibration of the reducer at each axis offset, over
    #    every other variable's levels.
    effect = (
        lf.group_by("axis_offset_mm")
        .agg(
            pl.col("reducer_planar_m").mean().alias("mean"),
            pl.col("reducer_planar_m").std().alias("sd"),
            pl.len().alias("n"),
        )
        .sort("axis_offset_mm")
        .collect()
    )
    print(effect)
    fig, ax = plt.subplots(figsize=(6, 4))
    se = effect["sd"] / np.sqrt(effect["n"])
    ax.errorbar(effect["axis_offset_mm"], effect["mean"] * 1e6, yerr=2 * se * 1e6, marker="o")
    ax.set_xlabel("hypoid axis offset E [mm]")
    ax.set_ylabel("reducer planar vibration [µm]")
    ax.set_title("Main effect of the axis offset (mean ± 2 s.e.)")
    fig.tight_layout()
    figure = out / "main-effect-axis_offset_mm.png"
    fig.savefig(figure, dpi=120)
    print(f"wrote {figure}")

    # 4. The five designs of lowest planar vibration, simulated again in one batch: the same
    #    batch integrator as the sweep, so the same numbers.
    best = lf.sort("reducer_planar_m").head(5).collect()
    designs = {v: best[v].to_numpy() for v in variables}
    designs |= {k: np.full(best.height, v) for k, v in fixed.items()}
    again = pl.DataFrame(drivesweep.simulate_batch(designs))
    print(again.select([*variables, "reducer_planar_m", "mesh_force_amp_n", "status"]))
    for m in ["reducer_planar_m", "mesh_force_amp_n", "support_accel_rms_ms2"]:
        a, b = again[m].to_numpy(), best[m].to_numpy()
        assert np.allclose(a, b, rtol=1e-12, atol=0.0), (m, a, b)
    print("simulate_batch on the best rows gives the dataset's numbers")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", type=Path, help="where the figure (and dataset) go")
    ap.add_argument("--data", type=Path, help="the main job's dataset, already made")
    a = ap.parse_args()
    if a.data is not None:
        resolved = yaml.safe_load((a.data / "sweep.yaml").read_text())
        if resolved.get("name") != "paper-factorial":
            ap.error(f"{a.data} is a result of {resolved.get('name')}, not paper-factorial")
    if a.out_dir is not None:
        a.out_dir.mkdir(parents=True, exist_ok=True)
        main(a.out_dir, a.data)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(Path(tmp), a.data)
