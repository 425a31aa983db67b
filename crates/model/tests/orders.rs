//! Order amplitudes on the model: exact against the window's own samples (Parseval), the same
//! on the scalar and the batch paths, and independent of the window's length on the orbit.

use drivesweep_model::batch::{simulate_batch, BatchOptions};
use drivesweep_model::integrate::simulate_with;
use drivesweep_model::orders::{Order, OrderAccumulator, OrderList, MAX_ORDERS, N_SIGNALS};
use drivesweep_model::{simulate, Derived, Params, Period, Simulation, Status};

/// The window's samples of every order signal, in the order of `SIGNALS` (torsion in rad).
fn window_signals(p: &Params, sim: &Simulation) -> Vec<[f64; N_SIGNALS]> {
    use drivesweep_model::driveline::idx::*;
    use drivesweep_model::N_DOF;
    let omega = p.speed_rpm * std::f64::consts::TAU / 60.0;
    let mut rows = Vec::new();
    simulate_with(
        p,
        sim,
        &OrderList::none(),
        Some(&mut |s: &drivesweep_model::Sample<'_>| {
            rows.push([
                s.dy[YM + N_DOF],
                s.dy[ZM + N_DOF],
                s.y[THETA_P] - omega * s.t,
                s.aux.mesh_force,
                s.aux.mesh_disp,
                s.y[YP],
                s.y[ZP],
            ]);
        }),
    )
    .unwrap();
    rows
}

/// The amplitudes of `orders` of the recorded `rows`, by the accumulator, for the set `p`
/// (the torsion in degrees, as reported).
fn amplitudes_of(
    p: &Params,
    dt: f64,
    rows: &[[f64; N_SIGNALS]],
    orders: &[Order],
) -> Vec<[f64; N_SIGNALS]> {
    let d = Derived::new(p);
    let mut out = Vec::new();
    for chunk in orders.chunks(MAX_ORDERS) {
        let list = OrderList::new(chunk).unwrap();
        let rot = list.rotation(&d, dt);
        let mut acc = OrderAccumulator::<f64>::new();
        for r in rows {
            acc.add_values(&rot, r);
        }
        let a = acc.finish(list.len());
        for j in 0..list.len() {
            out.push(std::array::from_fn(|s| a.amplitude[s][j]));
        }
    }
    out
}

/// On the orbit the window holds whole periods: the order powers A²/2 of every order the
/// window resolves (multiples of 1/q up to the Nyquist order), with the mean, add up to the
/// signal's mean square over the window (Parseval), to 1e-9.
#[test]
fn order_powers_add_up_to_the_mean_square() {
    let p = Params::default();
    let sim = Simulation::default();
    let period = Period::of(&p, sim.dt_s).unwrap();
    let rows = window_signals(&p, &sim);
    let n = rows.len();
    assert_eq!(n as u64, period.steps);
    let q = f64::from(period.revolutions);
    // bins m = 1 … n/2 − 1: order m/q; the Nyquist bin and the mean separately
    let orders: Vec<Order> = (1..n / 2).map(|m| Order::Shaft(m as f64 / q)).collect();
    let mut amps = amplitudes_of(&p, period.dt_s, &rows, &orders);
    for a in &mut amps {
        a[2] = a[2].to_radians(); // the rows hold the torsion in radians
    }
    for s in 0..N_SIGNALS {
        let mean = rows.iter().map(|r| r[s]).sum::<f64>() / n as f64;
        let mean_square = rows.iter().map(|r| r[s] * r[s]).sum::<f64>() / n as f64;
        let nyquist = rows
            .iter()
            .enumerate()
            .map(|(j, r)| if j % 2 == 0 { r[s] } else { -r[s] })
            .sum::<f64>()
            / n as f64;
        let powers: f64 = amps.iter().map(|a| a[s] * a[s] / 2.0).sum();
        let total = mean * mean + powers + nyquist * nyquist;
        let rel = (total - mean_square).abs() / mean_square;
        assert!(
            rel < 1e-9,
            "signal {s}: Σ powers {total:e} against mean square {mean_square:e} ({rel:e})"
        );
    }
}

/// The order amplitudes a run reports are those of its window's samples, and the orders the
/// excitations drive (2: joints and ripple; the mesh order) stand far above order 1, which
/// nothing excites.
#[test]
fn reported_orders_are_the_windows_and_follow_the_excitation() {
    let p = Params::default();
    let sim = Simulation::default();
    let period = Period::of(&p, sim.dt_s).unwrap();
    let list = OrderList::default();
    let out = simulate_with(&p, &sim, &list, None).unwrap();
    assert_eq!(out.status, Status::Ok);
    let got = out.orders.unwrap();
    let rows = window_signals(&p, &sim);
    let want = amplitudes_of(&p, period.dt_s, &rows, list.orders());
    for (j, w) in want.iter().enumerate() {
        for s in 0..N_SIGNALS {
            let g = got.amplitude[s][j];
            let w = w[s];
            assert!(
                (g - w).abs() <= 1e-12 * w.abs().max(1e-300),
                "order {j} signal {s}: {g:e} vs {w:e}"
            );
        }
    }
    // support acceleration y: order 2 against order 1
    let (o1, o2) = (got.amplitude[0][0], got.amplitude[0][1]);
    assert!(o2 > 1e3 * o1, "order 2 {o2:e} should dwarf order 1 {o1:e}");
    // mesh force: the mesh order is there
    assert!(
        got.amplitude[3][4] > 1.0,
        "mesh-order force {} N",
        got.amplitude[3][4]
    );
}

/// On the orbit one period and three give the same amplitudes (to the steady tolerance).
#[test]
fn one_period_and_three_agree() {
    let p = Params::default();
    let one = simulate(&p, &Simulation::default())
        .unwrap()
        .orders
        .unwrap();
    let three = simulate(
        &p,
        &Simulation {
            window_periods: 3.0,
            ..Simulation::default()
        },
    )
    .unwrap()
    .orders
    .unwrap();
    for s in 0..N_SIGNALS {
        for j in 0..one.n {
            let (a, b) = (one.amplitude[s][j], three.amplitude[s][j]);
            let scale = one.amplitude[s][..one.n]
                .iter()
                .cloned()
                .fold(0.0, f64::max);
            assert!(
                (a - b).abs() <= 1e-6 * scale,
                "signal {s} order {j}: {a:e} vs {b:e}"
            );
        }
    }
}

/// The batch path reports the order amplitudes of the scalar path, periodic and fixed, to the
/// 1e-9 that its sine and cosine kernels allow (relative to the signal's largest order).
#[test]
fn batch_orders_equal_scalar_orders() {
    let list = OrderList::parse(&["1", "2", "1.5", "fluct", "mesh", "3mesh"]).unwrap();
    for periodic in [1.0, 0.0] {
        let sets: Vec<Params> = (0..9)
            .map(|i| Params {
                speed_rpm: 900.0 + 250.0 * i as f64,
                fluct_order: if i % 3 == 0 { 1.5 } else { 2.0 },
                ..Params::default()
            })
            .collect();
        let sim = Simulation {
            periodic_steady_state: periodic,
            settle_s: 0.05,
            window_s: 0.04,
            ..Simulation::default()
        };
        let options = BatchOptions {
            orders: list,
            ..BatchOptions::default()
        };
        let batch = simulate_batch(&sets, &sim, &options).unwrap();
        for (i, (p, b)) in sets.iter().zip(&batch).enumerate() {
            let s = simulate_with(p, &sim, &list, None).unwrap();
            assert_eq!(s.status, b.status, "set {i}");
            let (s, b) = (s.orders.unwrap(), b.orders.unwrap());
            assert_eq!(s.n, b.n);
            for k in 0..N_SIGNALS {
                let scale = s.amplitude[k][..s.n].iter().cloned().fold(0.0, f64::max);
                for j in 0..s.n {
                    let d = (s.amplitude[k][j] - b.amplitude[k][j]).abs();
                    assert!(
                        d <= 1e-9 * scale,
                        "set {i} signal {k} order {j}: {d:e} of {scale:e}"
                    );
                }
            }
        }
    }
}

/// The physics the Campbell diagram predicts, which nothing here can tune: in a speed sweep of
/// 10 rpm steps across the speed where order 2 meets the first driveline torsion mode
/// (60·f/2 = 1400.8 rpm, f from the linearised, undamped modes of docs/model.md §8), the
/// order-2 amplitude of the pinion torsion (the mode is 86 % pinion) has a resonance peak at
/// the crossing or below it by the shift damping gives a peak (sqrt(1 − 2ζ²) of the undamped
/// frequency: under 3 % for ζ below 0.17), never above it by more than one step. It peaks at
/// 1380 rpm, 1.5 % below, as for ζ ≈ 0.12: so "within one speed step" holds for steps of 25 rpm
/// or more. The motor ripple is off: at its default order 2 it excites the same order at
/// another phase, and the sum of the two responses is a broad hump near 1250 rpm.
#[test]
fn order_two_peaks_at_the_campbell_critical_speed() {
    let p = Params {
        fluct_torque_nm: 0.0,
        ..Params::default()
    };
    let m = drivesweep_model::modes(&p).unwrap();
    let i = (0..m.frequencies_hz.len())
        .find(|&i| m.label(i) == "driveline torsion 1")
        .expect("a first driveline torsion mode");
    let f = m.frequencies_hz[i];
    let critical = 60.0 * f / 2.0;
    let step = 10.0;
    let speeds: Vec<f64> = (-30..=30)
        .map(|j| (critical / step).round() * step + j as f64 * step)
        .collect();
    let sets: Vec<Params> = speeds
        .iter()
        .map(|&s| Params { speed_rpm: s, ..p })
        .collect();
    let out = simulate_batch(&sets, &Simulation::default(), &BatchOptions::default()).unwrap();
    let list = OrderList::default();
    let o2 = list
        .orders()
        .iter()
        .position(|o| *o == Order::Shaft(2.0))
        .unwrap();
    let torsion = drivesweep_model::orders::signal_index("pinion_torsion").unwrap();
    let amp: Vec<f64> = out
        .iter()
        .map(|o| o.orders.unwrap().amplitude[torsion][o2])
        .collect();
    let peak = (0..amp.len())
        .max_by(|&a, &b| amp[a].total_cmp(&amp[b]))
        .unwrap();
    eprintln!(
        "mode {:.3} Hz: order-2 crossing {critical:.1} rpm, order-2 torsion peaks at {} rpm ({:.3e} °; {:.3e} ° at the ends)",
        f, speeds[peak], amp[peak], amp[0].max(amp[amp.len() - 1])
    );
    assert!(
        peak > 0 && peak + 1 < amp.len(),
        "the peak lies inside the sweep"
    );
    assert!(
        speeds[peak] <= critical + step && speeds[peak] >= 0.97 * critical,
        "peak {} rpm against {critical} rpm",
        speeds[peak]
    );
    assert!(
        amp[peak] > 1.5 * amp[0].max(amp[amp.len() - 1]),
        "a resonance peak, not a slope"
    );
}
