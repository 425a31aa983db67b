#!/usr/bin/env python3
"""The Python package's share of the capture set: what `import drivesweep` returns and raises.

Usage: python_api.py OUT_DIR (run from the capture folder capture.sh made, after it). Writes one
JSON-lines file of results and error messages, timings removed, and a batch table as Parquet.
"""
import json
import sys
from pathlib import Path

import drivesweep as ds
import pyarrow.parquet as pq

out = Path(sys.argv[1])
out.mkdir(parents=True, exist_ok=True)
lines = []


def drop_times(v):
    if isinstance(v, dict):
        return {k: drop_times(x) for k, x in v.items()
                if k not in ("wall_time_s", "points_per_s", "set_steps_per_s", "set_steps_per_s_batch",
                             "set_steps_per_s_scalar", "speedup")}
    if isinstance(v, list):
        return [drop_times(x) for x in v]
    return v


def record(name, f):
    try:
        r = f()
        lines.append({"call": name, "ok": drop_times(r) if not hasattr(r, "to_pandas") else str(r.schema)})
    except Exception as e:  # noqa: BLE001 - the message is the capture
        lines.append({"call": name, "error": type(e).__name__, "message": str(e)})


record("params", ds.params)
record("simulate", lambda: ds.simulate())
record("simulate-set", lambda: ds.simulate(flywheel_inertia_kgm2=0.2, steady_tol=1e-6))
record("simulate-fixed", lambda: ds.simulate(periodic_steady_state=False, settle_s=0.3, window_s=0.2))
record("simulate-case", lambda: ds.simulate("files/start-up.yaml"))
record("simulate-orders", lambda: ds.simulate(orders=[1, "mesh", 2.5]))
record("simulate-bad-name", lambda: ds.simulate(flywheel_inertia=0.2))
record("simulate-bad-range", lambda: ds.simulate(backlash_mm=-1))
record("simulate-bad-tol", lambda: ds.simulate(steady_tol=0))
record("modes", lambda: ds.modes(support_span_mm=60))
record("plan", lambda: ds.plan("files/small.yaml"))
record("plan-bad", lambda: ds.plan("files/sweep-misspelt.yaml"))
record("run", lambda: ds.run("files/small.yaml", out="py-small", threads=1))
record("load", lambda: str(ds.load("py-small").collect()))
designs = {"flywheel_inertia_kgm2": [0.1, 0.2, 0.3], "backlash_mm": [0.1, 0.15, 0.2]}
import pyarrow as pa
t = pa.table(ds.simulate_batch(designs, threads=1))
pq.write_table(t, out / "batch.parquet")
record("batch-schema", lambda: str(t.schema))
record("batch-fixed", lambda: pa.table(ds.simulate_batch(
    {"speed_rpm": [1000.0, 2000.0], "periodic_steady_state": [0.0, 0.0], "settle_s": [0.2, 0.2],
     "window_s": [0.1, 0.1]}, threads=1)).to_pylist())
record("batch-bad-name", lambda: ds.simulate_batch({"speed": [1000.0]}))
record("batch-bad-sim", lambda: ds.simulate_batch({"dt_s": [1e-5, 2e-5]}))
record("batch-bad-tol", lambda: ds.simulate_batch({"steady_tol": [0.0]}))
record("batch-bad-range", lambda: ds.simulate_batch({"backlash_mm": [0.1, -2.0]}))
(out / "api.jsonl").write_text("".join(json.dumps(x, sort_keys=True, default=str) + "\n" for x in lines))
print(f"{len(lines)} calls captured")
