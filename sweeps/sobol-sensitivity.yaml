# Saltelli's scheme for Sobol sensitivity indices of the four design variables:
# N = 256 base samples × (d + 2) = 1,536 points, each on its periodic steady state.
name: sobol-sensitivity
seed: 0
base: {torque_nm: 50, speed_rpm: 1500}
simulation: {dt_s: 1.0e-5}   # each point on its periodic steady state (the default)
design:
  sobol:
    samples: 256
    saltelli: true
    variables:
      flywheel_inertia_kgm2: {min: 0.1, max: 0.3}
      support_span_mm: {min: 40, max: 120}
      axis_offset_mm: {min: 20, max: 60}
      backlash_mm: {min: 0.1, max: 0.2}
output: {dir: results/sobol-sensitivity}
