# The sweep the Slurm CI test runs as a 4-task job array: 8 speeds × 2 backlashes = 16 points
# in 4 parts of 4, short windows.
name: slurm-ci
seed: 3
base: {torque_nm: 50}
simulation: {dt_s: 1.0e-5, settle_s: 0.05, window_s: 0.02}
design:
  full_factorial:
    speed_rpm: {min: 500, max: 4000, levels: 8}
    backlash_mm: {values: [0.1, 0.2]}
output: {part_points: 4}
