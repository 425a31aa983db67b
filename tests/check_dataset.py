#!/usr/bin/env python3
"""Loads a `sweep run` dataset the way analysts do and checks it.

    python3 tests/check_dataset.py DATASET_DIR SWEEP_BIN

- `polars.scan_parquet("DIR/points/*.parquet")` and `pyarrow.dataset` both read it (the parts
  lie alone in `DIR/points`; sensitivity.parquet of `sweep sensitivity`, a different table,
  lies beside it; tests/check_readers.py runs every reader's one-liner);
- columns: point_id (uint64), the varied parameters, every section-10 measure (float64), the
  order amplitudes of the sweep's `orders` (float64, `unit`, `signal`, `order` in their
  metadata), the joint-angle rule's two excitations, how each answer was reached (steady_error, settle_periods, period_multiple, dt_used_s, set_steps), status
  (string); every float column carries its unit in the field metadata;
- the row count equals summary.json's points; the file metadata holds the configuration,
  the engine version and the seed;
- one row equals `sweep simulate --json` at the same parameters (1e-8 relative, the same
  periods and steps; the order amplitudes to 1e-8 of the signal's largest order): the batch path of the sweep against the scalar reference of simulate.
"""
import json
import subprocess
import sys
from pathlib import Path

import polars as pl
import pyarrow.dataset as ds
import yaml

MEASURES = [
    "reducer_torsion_deg", "reducer_planar_m", "gear_planar_m",
    "support_accel_y_peak_ms2", "support_accel_z_peak_ms2", "support_accel_rms_ms2",
    "mesh_force_mean_n", "mesh_force_amp_n", "dte_rms_m",
    "contact_loss_frac", "backside_contact_frac", "pinion_speed_fluct_rpm",
]
STEADY = ["steady_error", "settle_periods", "period_multiple", "dt_used_s", "set_steps"]
JOINTS = ["joint_torsional_accel_rad_s2", "joint_inertial_accel_rad_s2"]


def main(d: str, sweep: str) -> None:
    d = Path(d)
    summary = json.loads((d / "summary.json").read_text())
    resolved = yaml.safe_load((d / "sweep.yaml").read_text())
    variables = [v["name"] for v in resolved["variables"]]

    lf = pl.scan_parquet(str(d / "points" / "*.parquet"))
    df = lf.collect()
    assert df.height == summary["points"] == resolved["points"], (df.height, summary)
    schema = ds.dataset(sorted(str(p) for p in (d / "points").glob("part-*.parquet")), format="parquet").schema
    orders = [f.name for f in schema if f.metadata and b"signal" in f.metadata]
    assert len(orders) == 7 * len(resolved["orders"]), (orders, resolved["orders"])
    want = ["point_id", *variables, *MEASURES, *orders, *JOINTS]
    assert df.columns[:len(want)] == want, df.columns
    # how each answer was reached, the Floquet verdict, the Poincaré samples, the status, and
    # the continuation columns (null in a sweep without continuation)
    tail = STEADY + ["floquet_max_abs", "floquet_kind", "poincare_dtheta_p_rad_s", "status",
                     "branch", "path", "jump"]
    assert set(df.columns[len(want):]) == set(tail), df.columns
    if resolved.get("simulation", {}).get("continuation") is None:
        assert df["branch"].null_count() == df.height and df["jump"].null_count() == df.height
    assert df.schema["point_id"] == pl.UInt64
    assert df.schema["status"] == pl.String
    for c in [*variables, *MEASURES]:
        assert df.schema[c] == pl.Float64, (c, df.schema[c])
    assert sorted(df["point_id"].to_list()) == list(range(df.height))

    parts = sorted(str(p) for p in (d / "points").glob("part-*.parquet"))
    dataset = ds.dataset(parts, format="parquet")
    table = dataset.to_table()
    assert table.num_rows == df.height
    for f in table.schema:
        if str(f.type) == "double":
            assert f.metadata and b"unit" in f.metadata, f"{f.name} has no unit"
    meta = dataset.schema.metadata or {}
    assert b"drivesweep.config" in meta and b"drivesweep.engine_version" in meta, meta.keys()
    assert meta[b"drivesweep.seed"].decode() == str(resolved["seed"])

    # the rows an analysis reads: `ok` in the periodic mode, `transient` in the fixed one
    fixed = resolved.get("simulation", {}).get("periodic_steady_state") is False
    analysed = "transient" if fixed else "ok"
    assert df.schema["period_multiple"] == pl.UInt32
    row = df.filter(pl.col("status") == analysed).sort("point_id").row(-1, named=True)
    args = [sweep, "simulate", "--json", "--orders", ",".join(str(o) for o in resolved["orders"])]
    for k, v in resolved["base"].items():
        args += ["--set", f"{k}={v}"]
    for k, v in resolved["simulation"].items():
        v = str(v).lower() if isinstance(v, bool) else v
        args += ["--set", f"{k}={v}"]
    for k in variables:
        args += ["--set", f"{k}={row[k]!r}"]
    ref = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
    assert ref["status"] == row["status"] == analysed
    assert ref["period_multiple"] == row["period_multiple"]
    worst = 0.0
    for m in MEASURES:
        a, b = row[m], ref[m]
        scale = max(abs(a), abs(b))
        rel = 0.0 if scale < 1e-300 else abs(a - b) / scale
        worst = max(worst, rel)
        # 1e-8: reducer_torsion_deg is the half range of θP − Ω·t, a difference of two angles
        # that reach ~600 rad at 4000 rpm after 1.4 s, against a torsion of ~6e-5 rad; rounding
        # of θP alone (1e-16 × 600 rad) is then ~1e-9 of the measure, so two correct code paths
        # (SIMD kernels vs libm) can differ by a few 1e-9 there. The batch-vs-scalar property
        # test (crates/model/tests/batch.rs) holds 1e-9 on shorter runs.
        assert rel <= 1e-8, (m, a, b)
    by_signal = {}
    for name in orders:
        signal = schema.field(name).metadata[b"signal"].decode()
        by_signal.setdefault(signal, []).append(name)
    for signal, names in by_signal.items():
        scale = max(abs(ref["orders"][n]) for n in names)
        for n in names:
            assert abs(row[n] - ref["orders"][n]) <= 1e-8 * scale, (n, row[n], ref["orders"][n])
    for j in JOINTS:
        assert abs(row[j] - ref[j]) <= 1e-12 * abs(ref[j]), (j, row[j], ref[j])
    for k in ("settle_periods", "set_steps", "dt_used_s"):
        assert row[k] == ref[k], (k, row[k], ref[k])
    if row["settle_periods"] is not None:
        # (PyYAML reads an exponent without a dot, 1e-6, as a string)
        assert row["steady_error"] <= float(resolved["simulation"].get("steady_tol", 1e-6)), row
    print(f"dataset {d}: {df.height} rows, {len(df.columns)} columns, units on every float column; "
          f"point {row['point_id']} equals `sweep simulate --json` (worst relative difference {worst:.2e})")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
