# The paper's validation case (Sec. 3): 50 N·m, 1500 rpm, current design (Table 5).
# sweep simulate sweeps/validation.yaml
torque_nm: 50
speed_rpm: 1500
flywheel_inertia_kgm2: 0.2
support_span_mm: 82.5
axis_offset_mm: 38
backlash_mm: 0.15
# the window: 10 periods of the orbit (0.4 s at 1500 rpm) for the time-history figures
window_periods: 10
