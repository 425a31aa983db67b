# The run-up an NVH engineer plots against order lines: the baseline design from 500 to
# 4000 rpm in 50 rpm steps (71 points) at 50 N·m.
name: speed-sweep
seed: 0
base: {torque_nm: 50}
simulation: {dt_s: 1.0e-5}   # each point on its periodic steady state (the default)
design:
  full_factorial:
    speed_rpm: {min: 500, max: 4000, levels: 71}
output: {dir: results/speed-sweep}
