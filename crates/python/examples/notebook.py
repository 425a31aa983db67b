"""A notebook's session in plain Python (CI runs it): run a sweep, load it with polars, draw a
main effect with matplotlib, and simulate the best designs again on the batch integrator at a
second operating point.

    python3 crates/python/examples/notebook.py [OUT_DIR]    (default: a temporary folder)
"""

import os
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402

import drivesweep  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
os.makedirs(out, exist_ok=True)

# 1. a sweep: 3 flywheel inertias x 2 backlashes, each point on its periodic steady state
result = drivesweep.run(ROOT / "sweeps" / "small.yaml", out=out / "small", overwrite=True)
print(f"{result['summary']['points']} points in {result['summary']['wall_time_s']:.2f} s")

# 2. the dataset as a polars LazyFrame; the main effect of the flywheel inertia
df = drivesweep.load(result["dir"]).filter(pl.col("status") == "ok").collect()
effect = (
    df.group_by("flywheel_inertia_kgm2")
    .agg(pl.col("reducer_torsion_deg").mean())
    .sort("flywheel_inertia_kgm2")
)
print(effect)
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.plot(effect["flywheel_inertia_kgm2"], effect["reducer_torsion_deg"], "o-")
ax.set_xlabel("flywheel inertia [kg·m²]")
ax.set_ylabel("reducer torsion [°]")
ax.set_title("main effect (mean over backlash)")
fig.tight_layout()
fig.savefig(out / "main-effect.png", dpi=100)
print(f"wrote {out / 'main-effect.png'}")

# 3. the two best designs, again at 3000 rpm and 80 N·m, on the batch integrator
best = df.sort("reducer_torsion_deg").head(2).select("flywheel_inertia_kgm2", "backlash_mm")
again = pl.DataFrame(
    drivesweep.simulate_batch(best.with_columns(speed_rpm=3000.0, torque_nm=80.0))
)
print(again.select("flywheel_inertia_kgm2", "backlash_mm", "reducer_torsion_deg", "status"))
assert again.height == 2 and (again["status"] == "ok").all()
