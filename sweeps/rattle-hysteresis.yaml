# Gear rattle at light load, swept up and then down in speed as on a rig: 20 N·m, shaft damping
# ratio 0.01, 0.2 mm backlash. The backlash softens the mesh, so the mesh-order resonance near
# 3450 rpm bends down to about 2950 rpm: going up, the teeth stay in contact until a jump onto
# the rattling orbit between 2975 and 3000 rpm; coming down, the rattling orbit carries on to
# about 2925 rpm, where it loses stability (docs/model.md §7e). Every point twice, once per
# branch, with the Floquet multipliers of every orbit (floquet: true).
name: rattle-hysteresis
seed: 0
base:
  torque_nm: 20
  shaft_damping_ratio: 0.01
  backlash_mm: 0.2
  te_phase_1_deg: 180
  mesh_ripple_phase_1_deg: 180
simulation: {continuation: up_down, floquet: true}
design:
  full_factorial:
    speed_rpm: {min: 2850, max: 3050, levels: 9}
output: {dir: results/rattle-hysteresis}
