"""pymoo's NSGA-II on the driveline, the engine as its vectorised problem.

    python3 examples/pymoo_tradeoff.py [SWEEP_BIN] [--front DIR]

The problem is that of `sweeps/nsga2-tradeoff.yaml`, read from the file itself: the four
design variables of Table 5 within their bounds, two objectives (the reducer's planar
vibration `reducer_planar_m` and the mesh-force amplitude `mesh_force_amp_n`, each divided by
its value at the current design, as `sweep optimize` does), at the file's operating point
and simulation settings. Each generation is one `drivesweep.simulate_batch` call: the
population is one batch through the SIMD integrator, the GIL released while it runs. A design
whose answer is not `ok` (diverged, not settled) scores +inf on both objectives, as it does in
`sweep optimize`.

With the file's budget (population 40, 30 generations counting the first), the script runs
pymoo's NSGA-II, then `sweep optimize` on the same file (SWEEP_BIN, default
target/release/sweep), and prints both fronts' hypervolumes against one reference point (the
worst value of each objective over both fronts, 10 % of the fronts' span further out).
`--front DIR` takes the engine's front from a folder `sweep optimize sweeps/nsga2-tradeoff.yaml`
already wrote (`DIR/pareto.parquet`) instead of running it again.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import polars as pl
import yaml
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize

import drivesweep

ROOT = Path(__file__).resolve().parent.parent
SWEEP_FILE = ROOT / "sweeps" / "nsga2-tradeoff.yaml"


class DrivelineTradeoff(Problem):
    """The sweep file's design variables and objectives, evaluated a population at a time."""

    def __init__(self, spec: dict):
        self.names = list(spec["variables"])
        bounds = np.array([spec["variables"][n] for n in self.names], dtype=float)
        self.objectives = list(spec["objectives"])
        # every parameter the file sets besides the variables: operating point, simulation
        self.fixed = {**spec.get("base", {}), **spec["operating_point"], **spec["simulation"]}
        super().__init__(
            n_var=len(self.names), n_obj=len(self.objectives), xl=bounds[:, 0], xu=bounds[:, 1]
        )
        current = drivesweep.simulate(**self.fixed)
        assert current["status"] == "ok", current["status"]
        self.baseline = np.array([current[m] for m in self.objectives])
        self.evaluations = 0

    def raw(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The objective measures of the rows of `x` and whether each answer is `ok`."""
        designs = {n: x[:, k] for k, n in enumerate(self.names)}
        designs |= {n: np.full(len(x), float(v)) for n, v in self.fixed.items()}
        table = pl.DataFrame(drivesweep.simulate_batch(designs))
        self.evaluations += len(x)
        values = table.select(self.objectives).to_numpy()
        return values, (table["status"] == "ok").to_numpy()

    def _evaluate(self, x, out, *args, **kwargs):
        values, ok = self.raw(np.atleast_2d(x))
        f = values / self.baseline
        f[~ok] = np.inf
        out["F"] = f


def pymoo_front(spec: dict, seed: int) -> tuple[np.ndarray, int]:
    """pymoo's final non-dominated front (objectives relative to the current design) and the
    number of designs it evaluated, with the sweep file's population and generations."""
    problem = DrivelineTradeoff(spec)
    result = minimize(
        problem,
        NSGA2(pop_size=spec["population"]),
        ("n_gen", spec["generations"]),
        seed=seed,
        verbose=False,
    )
    return np.atleast_2d(result.F), problem.evaluations


def sweep_front(spec: dict, sweep_bin: str, done: Path | None = None) -> np.ndarray:
    """`sweep optimize`'s final Pareto front of the same file (its `pareto.parquet`): run now,
    or read from `done`, a folder that `sweep optimize` of this file wrote."""
    columns = [f"{m}_rel" for m in spec["objectives"]]
    if done is not None:
        config = json.loads((Path(done) / "best.json").read_text())["config"]
        assert config["name"] == spec["name"], f"{done} is {config['name']}, not {spec['name']}"
        return pl.read_parquet(Path(done) / "pareto.parquet").select(columns).to_numpy()
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sweep_bin, "optimize", str(SWEEP_FILE), "--out", f"{tmp}/o", "--quiet"],
            check=True,
            capture_output=True,
        )
        front = pl.read_parquet(f"{tmp}/o/pareto.parquet")
    return front.select(columns).to_numpy()


def hypervolumes(*fronts: np.ndarray) -> list[float]:
    """Each front's hypervolume against one reference point: per objective the worst value
    over all fronts plus 10 % of their joint span."""
    every = np.vstack(fronts)
    worst, best = every.max(axis=0), every.min(axis=0)
    indicator = HV(ref_point=worst + 0.1 * (worst - best))
    return [float(indicator(f)) for f in fronts]


def main(sweep_bin: str, front: Path | None = None, seed: int = 1) -> dict:
    """Runs the comparison, prints it, and returns its figures: both fronts, pymoo's
    evaluation count and the two hypervolumes."""
    spec = yaml.safe_load(SWEEP_FILE.read_text())
    mine, evaluations = pymoo_front(spec, seed=seed)
    theirs = sweep_front(spec, sweep_bin, front)
    hv_pymoo, hv_sweep = hypervolumes(mine, theirs)
    print(f"pymoo NSGA-II: {len(mine)} designs on its front after {evaluations} evaluations")
    print(f"sweep optimize: {len(theirs)} designs on its front")
    print(f"hypervolume: pymoo {hv_pymoo:.6g}, sweep optimize {hv_sweep:.6g} "
          f"({100 * (hv_pymoo / hv_sweep - 1):+.2f} %)")
    return {"spec": spec, "pymoo_front": mine, "sweep_front": theirs,
            "evaluations": evaluations, "hv_pymoo": hv_pymoo, "hv_sweep": hv_sweep}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_bin", nargs="?", default=str(ROOT / "target" / "release" / "sweep"))
    ap.add_argument("--front", type=Path, help="a folder sweep optimize of the file wrote")
    a = ap.parse_args()
    main(a.sweep_bin, a.front)
