# The paper's intelligent design (Liu et al., Machines 2022, 10, 428, Sec. 4, Fig. 12-13):
# the elitist GA of Fig. 9 with a population of 20 on the four design variables of Table 5,
# at the validation operating point (50 N·m, 1500 rpm).
#
#   sweep optimize sweeps/paper-ga.yaml            # writes results/paper-ga/
#
# Fitness = mean of the three measures, each divided by its value at the current design
# (Table 5: 0.2 kg·m², 82.5 mm, 38 mm, 0.15 mm), so the current design scores 1.
# The paper reports its optimum after 14 generations: 0.2959 kg·m², 119.92 mm, 56.9 mm, 0.1 mm,
# torsion 0.32°, planar 4.75e-7 m.
name: paper-ga
algorithm: paper
population: 20
generations: 60           # at most, counting the initial population
stall_generations: 20     # stop when the best has not improved for 20 generations,
stall_tolerance: 1.0e-4   # by more than 0.01 % (the GA keeps finding last-digit gains along
                          # the backlash, which the objectives hardly depend on)
seed: 1
variables:                # Table 5's ranges
  flywheel_inertia_kgm2: [0.1, 0.3]
  support_span_mm: [40, 120]
  axis_offset_mm: [20, 60]
  backlash_mm: [0.1, 0.2]
objectives:               # the paper's torsional and planar vibration of the main reducer, and
  reducer_torsion_deg: 1  # the support acceleration (the support span acts on the support only)
  reducer_planar_m: 1
  support_accel_rms_ms2: 1
# Every candidate is measured on its periodic steady state (steady_error ≤ 1e-6), one period
# (0.04 s at 1500 rpm) as the window: typically 5–8 periods, 20,000–32,000 RK4 steps.
simulation: {dt_s: 1.0e-5}   # each point on its periodic steady state (the default)
operating_point: {torque_nm: 50, speed_rpm: 1500}
