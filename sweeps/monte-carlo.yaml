# 10,000 designs drawn uniformly within Table 5's ranges (and the damping ratios' ranges),
# at the validation operating point (50 N·m, 1500 rpm).
name: monte-carlo
seed: 2022
base: {torque_nm: 50, speed_rpm: 1500}
simulation: {dt_s: 1.0e-5}   # each point on its periodic steady state (the default)
design:
  monte_carlo:
    samples: 10000
    variables:
      flywheel_inertia_kgm2: {uniform: {min: 0.1, max: 0.3}}
      support_span_mm: {uniform: {min: 40, max: 120}}
      axis_offset_mm: {uniform: {min: 20, max: 60}}
      backlash_mm: {uniform: {min: 0.1, max: 0.2}}
      shaft_damping_ratio: {uniform: {min: 0.005, max: 0.075}}
      mesh_damping_ratio: {uniform: {min: 0.03, max: 0.17}}
# 16 part files of 625 points: up to 16 Slurm array tasks (README: sweep slurm … --shards 16)
output: {dir: results/monte-carlo, part_points: 625}
