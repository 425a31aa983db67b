#!/usr/bin/env python3
"""Cross-check `sweep simulate --json` against the independent pure-Python implementation of
docs/model.md in tools/reference/model.py, on cases that exercise every branch of the model.

Each case runs a short simulation in both and compares every section-10 measure to 1e-6
relative (values below an absolute floor per unit are compared absolutely). Exit 1 on any
disagreement. Usage: python3 tests/reference_check.py [path/to/sweep]
"""
import json
import subprocess
import sys
import time

SWEEP = sys.argv[1] if len(sys.argv) > 1 else "target/release/sweep"
SHORT = {"settle_s": 0.1, "window_s": 0.05}
# The Python reference implements the fixed mode (settle, then window); the engine is run in it
# too. Its periodic steady state is checked against long-settled runs of this same fixed mode in
# crates/model/tests/steady.rs.
FIXED = ["--set", "periodic_steady_state=0"]
MEASURES = [
    "reducer_torsion_deg", "reducer_planar_m", "gear_planar_m",
    "support_accel_y_peak_ms2", "support_accel_z_peak_ms2", "support_accel_rms_ms2",
    "mesh_force_mean_n", "mesh_force_amp_n", "dte_rms_m",
    "contact_loss_frac", "backside_contact_frac", "pinion_speed_fluct_rpm",
]

CASES = {
    "defaults": {},
    "bent joints, phases, speed": {"alpha1_deg": 6, "alpha2_deg": 3, "alpha3_deg": 9,
                                   "joint2_phase_deg": 40, "joint3_phase_deg": -25,
                                   "speed_rpm": 2600, "fluct_phase_deg": 70},
    "light load rattles in the backlash": {"torque_nm": 2, "fluct_torque_nm": 8, "backlash_mm": 0.2,
                                          "mesh_damping_in_backlash": 0, "alpha2_deg": 2},
    "coast torque on the back flank": {"torque_nm": -40, "speed_rpm": 900},
    "damping ratio and geometry stiffness": {"shaft_damping_ratio": 0.03, "stiffness_from_geometry": 1,
                                             "mesh_damping_ratio": 0.15},
    "design corner": {"flywheel_inertia_kgm2": 0.3, "support_span_mm": 119.9, "axis_offset_mm": 60,
                      "backlash_mm": 0.1, "mesh_stiffness_n_per_m": 3e8, "support_mass_kg": 4},
    "harmonic phases": {"mesh_ripple_phase_1_deg": 50, "te_phase_1_deg": -80, "te_amp_1_um": 12,
                        "governor_bandwidth_hz": 4, "fluct_order": 1.5},
}

FLOOR = 1e-300


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return json.loads(r.stdout)


def sets(overrides):
    out = []
    for k, v in {**SHORT, **overrides}.items():
        out += ["--set", f"{k}={v}"]
    return out


def main():
    worst_all, failed = 0.0, 0
    for name, overrides in CASES.items():
        t = time.time()
        rust = run([SWEEP, "simulate", "--json", *FIXED, *sets(overrides)])
        py = run([sys.executable, "tools/reference/model.py", *sets(overrides)])
        # the fixed mode (which the reference implements): a transient, never `ok`
        assert rust["status"] == py["status"] == "transient", (rust["status"], py["status"])
        worst, where = 0.0, None
        for key in MEASURES:
            a, b = rust[key], py[key]
            scale = max(abs(a), abs(b))
            err = 0.0 if scale < FLOOR else abs(a - b) / scale
            if err > worst:
                worst, where = err, key
        ok = worst <= 1e-6
        failed += not ok
        worst_all = max(worst_all, worst)
        print(f"{'ok  ' if ok else 'FAIL'} {name:<40} worst relative difference {worst:.2e} ({where}) "
              f"[{time.time() - t:.1f} s]")
    print(f"{len(CASES) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
