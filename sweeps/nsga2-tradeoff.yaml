# NSGA-II on the four design variables of Table 5 (Liu et al., Machines 2022, 10, 428) at the
# validation operating point (50 N·m, 1500 rpm), with two objectives that pull apart:
#
#   sweep optimize sweeps/nsga2-tradeoff.yaml      # writes results/nsga2-tradeoff/
#
# A larger hypoid axis offset lowers the reducer's planar vibration (about −35 % over
# 20–60 mm in sweeps/paper-factorial.yaml) but raises the dynamic mesh-force amplitude
# (about +1.6 %), so the final Pareto front is a curve over the offset rather than one
# corner; the flywheel inertia lowers both and goes to its upper bound.
# Each objective is reported relative to the current design (value / baseline).
name: nsga2-tradeoff
algorithm: nsga2
population: 40
generations: 30
seed: 1
variables:
  flywheel_inertia_kgm2: [0.1, 0.3]
  support_span_mm: [40, 120]
  axis_offset_mm: [20, 60]
  backlash_mm: [0.1, 0.2]
objectives:
  reducer_planar_m: 1
  mesh_force_amp_n: 1
simulation: {dt_s: 1.0e-5}   # each point on its periodic steady state (the default)
operating_point: {torque_nm: 50, speed_rpm: 1500}
