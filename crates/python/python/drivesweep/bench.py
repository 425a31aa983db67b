"""``python -m drivesweep.bench``: simulate_batch's throughput against ``sweep bench``'s, in
one process.

Both run the benchmark's work: the default model in the fixed mode, ``--steps`` RK4 steps per
set (all in the measurement window), ``--sets`` sets, on every core. ``sweep bench``'s figure
is measured by the engine itself (``drivesweep.bench``, the code of ``sweep bench``);
``simulate_batch`` gets the same sets as a table of columns (built in Python, validated and
simulated in Rust, returned as an Arrow table), timed from the call to the returned table.
The runs alternate, ``--repeat`` times each, and the best of each is compared."""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import drivesweep


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m drivesweep.bench", description=__doc__)
    ap.add_argument("--sets", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()
    dt = 1e-5
    designs = {
        "periodic_steady_state": np.zeros(a.sets),
        "settle_s": np.zeros(a.sets),
        "window_s": np.full(a.sets, a.steps * dt),
        "dt_s": np.full(a.sets, dt),
    }
    engine, ours = [], []
    simd = ""
    for _ in range(a.repeat):
        f = drivesweep.bench(a.sets, a.steps, a.threads)
        engine.append(f["batch_set_steps_per_s"])
        simd = f"SIMD {f['simd']} ({f['simd_width']} lanes), {f['threads']} threads"
        t0 = time.perf_counter()
        t = drivesweep.simulate_batch(designs, threads=a.threads)
        s = time.perf_counter() - t0
        assert t.num_rows == a.sets
        ours.append(a.sets * a.steps / s)
    e, o = max(engine), max(ours)
    r = {
        "sets": a.sets,
        "steps": a.steps,
        "sweep_bench_set_steps_per_s": e,
        "simulate_batch_set_steps_per_s": o,
        "ratio": o / e,
        "simd": simd,
        "all_sweep_bench": engine,
        "all_simulate_batch": ours,
    }
    if a.json:
        print(json.dumps(r))
        return
    print(f"{a.sets} sets x {a.steps} steps, {simd}, best of {a.repeat}:")
    print(f"  sweep bench (batch path)  {e:14.0f} set-steps/s")
    print(f"  simulate_batch            {o:14.0f} set-steps/s")
    print(f"  ratio                     {o / e:14.3f}")


if __name__ == "__main__":
    main()
