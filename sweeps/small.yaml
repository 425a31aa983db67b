# The shape of a sweep file: 3 flywheel inertias × 2 backlashes = 6 points.
name: small
seed: 7
base: {torque_nm: 50, speed_rpm: 1500}
simulation: {dt_s: 1.0e-5}   # each point on its periodic steady state (the default)
design:
  full_factorial:
    flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 3}
    backlash_mm: {values: [0.1, 0.2]}
output: {dir: results/small}
