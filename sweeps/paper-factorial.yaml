# The paper's four design variables over Table 5's ranges at 5 levels each, with the shaft and
# mesh damping ratios at 3 levels each: 5^4 × 3^2 = 5,625 points, at the validation operating
# point (50 N·m, 1500 rpm). Each point on its periodic steady state (the default: steady_error
# ≤ 1e-6, a one-period window), 5–7 periods of 4,000 RK4 steps at dt = 1e-5 s.
name: paper-factorial
seed: 1
base: {torque_nm: 50, speed_rpm: 1500}
simulation: {dt_s: 1.0e-5}   # each point on its periodic steady state (the default)
design:
  full_factorial:
    flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 5}
    support_span_mm: {min: 40, max: 120, levels: 5}
    axis_offset_mm: {min: 20, max: 60, levels: 5}
    backlash_mm: {min: 0.1, max: 0.2, levels: 5}
    shaft_damping_ratio: {min: 0.005, max: 0.075, levels: 3}
    mesh_damping_ratio: {min: 0.03, max: 0.17, levels: 3}
output: {dir: results/paper-factorial}
