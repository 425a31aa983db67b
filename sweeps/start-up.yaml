# The one transient example: the start-up from the preloaded initial condition (MODEL §7),
# in the fixed mode. At shaft damping ratio 0.005 the torsional transient takes tens of
# seconds to die out; the periodic steady state of the same case is what `sweep simulate`
# gives without the first line.
# sweep simulate sweeps/start-up.yaml --out results/start-up --every 10 && sweep plot results/start-up
periodic_steady_state: false
settle_s: 0
window_s: 1.5
shaft_damping_ratio: 0.005
mesh_damping_ratio: 0.03
torque_nm: 50
speed_rpm: 1500
