"""pymoo's NSGA-II on the objectives of sweeps/nsga2-tradeoff.yaml, evaluated by the engine's
batch integrator: a vectorised pymoo ``Problem`` whose ``_evaluate`` hands each generation to
``drivesweep.simulate_batch`` as one batch.

    python3 crates/python/examples/pymoo_nsga2.py

The problem is the sweep file's: the four design variables of Table 5 within their bounds,
at 50 N·m and 1500 rpm on the periodic steady state, minimising reducer_planar_m and
mesh_force_amp_n, each divided by its value at the baseline (the model's defaults at the
operating point), the normalisation ``sweep optimize`` uses. A point that does not end ``ok``
scores ``PENALTY`` on both. Population 40, 30 generations: the sweep file's budget.
"""

from __future__ import annotations

import numpy as np
import polars as pl

import drivesweep

VARIABLES = {
    "flywheel_inertia_kgm2": (0.1, 0.3),
    "support_span_mm": (40.0, 120.0),
    "axis_offset_mm": (20.0, 60.0),
    "backlash_mm": (0.1, 0.2),
}
OBJECTIVES = ["reducer_planar_m", "mesh_force_amp_n"]
OPERATING_POINT = {"torque_nm": 50.0, "speed_rpm": 1500.0, "dt_s": 1e-5}
PENALTY = 10.0


def make_problem():
    from pymoo.core.problem import Problem

    baseline = drivesweep.simulate(**OPERATING_POINT)
    scale = np.array([baseline[o] for o in OBJECTIVES])

    class Driveline(Problem):
        def __init__(self):
            lo, hi = zip(*VARIABLES.values())
            super().__init__(n_var=len(VARIABLES), n_obj=len(OBJECTIVES), xl=np.array(lo),
                             xu=np.array(hi))
            self.evaluations = 0

        def _evaluate(self, x, out, *args, **kwargs):
            n = x.shape[0]
            designs = {name: x[:, k] for k, name in enumerate(VARIABLES)}
            designs.update({k: np.full(n, v) for k, v in OPERATING_POINT.items()})
            t = pl.DataFrame(drivesweep.simulate_batch(designs))
            f = t.select(OBJECTIVES).to_numpy() / scale
            f[(t["status"] != "ok").to_numpy()] = PENALTY
            out["F"] = f
            self.evaluations += n

    return Driveline()


def run(pop_size: int = 40, generations: int = 30, seed: int = 1):
    """pymoo's NSGA-II on the problem; returns (the final non-dominated objectives, the
    number of evaluations)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    problem = make_problem()
    res = minimize(problem, NSGA2(pop_size=pop_size), ("n_gen", generations), seed=seed,
                   verbose=False)
    return np.atleast_2d(res.F), problem.evaluations


def hypervolume(front: np.ndarray, reference) -> float:
    """The area dominated by a two-objective front (minimisation) up to ``reference``."""
    pts = sorted({(float(a), float(b)) for a, b in front if a < reference[0] and b < reference[1]})
    area, best_b = 0.0, reference[1]
    for a, b in pts:  # by the first objective, rising
        if b < best_b:
            area += (reference[0] - a) * (best_b - b)
            best_b = b
    return area


if __name__ == "__main__":
    front, evaluations = run()
    ref = (1.0, 1.05)
    print(f"{evaluations} evaluations, {len(front)} points on pymoo's front")
    print(f"hypervolume w.r.t. {ref}: {hypervolume(front, ref):.6f}")
