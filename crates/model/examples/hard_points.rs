//! Labelled hard points of the driveline (issue 24): long-settled truths of rattle points,
//! subharmonics, quasi-periodic and chaotic motion, for the tests of the periodic solver.
//!
//! For each case: plain settling from the initial condition of docs/model.md §7 for
//! `settle_s` (whole periods T_p at dt = T_p/ceil(T_p/1e-5), t restarting at 0 each period
//! after the rigid rotation is removed, exactly as the solver's Poincaré map), then
//! `RECORD` more periods of Poincaré samples. The motion is period n (n ≤ 16) when the
//! samples repeat after n periods to `PERIOD_TOL` in every state value, each relative to the
//! orbit's own size for its kind (over the last period: the torsion θP − Ω·t for angles and
//! η, the largest range of a translation, of an angular rate, of a translation rate). For a
//! period-n point the truth is the §10 measures over n periods from the last sample (as
//! `integrate_period` accumulates them), and its accuracy the largest relative change of the
//! measures (contact fractions aside) against the same window 100 periods (rounded up to a
//! multiple of n) earlier. Otherwise the 0-1 test (`motion::zero_one_k`) on three
//! observables, the dominant frequency of the Poincaré samples (rotation number) and a
//! Benettin estimate of the largest Lyapunov exponent label it.
//!
//! ```sh
//! cargo run --release -p drivesweep-model --example hard_points -- list [NAME ...]   # JSON list
//! cargo run --release -p drivesweep-model --example hard_points -- case 60 torque_nm=5 ...
//! ```
//!
//! A throw-away tool: its output, `crates/model/tests/data/hard_points.json`, is what is kept.

use drivesweep_model::driveline::idx::{THETA_P, ZP};
use drivesweep_model::motion::zero_one_k;
use drivesweep_model::rk4::{rk4_step_f64, Driveline};
use drivesweep_model::{
    initial_state, Derived, MeasureAccumulator, Measures, Params, Period, Simulation, State,
    MEASURE_NAMES, N_STATE,
};
use rayon::prelude::*;

/// Poincaré samples recorded after settling.
const RECORD: usize = 1000;
/// Largest period multiple tried.
const MAX_MULTIPLE: usize = 16;
/// A period-n orbit repeats to this, relative to the orbit's size per kind of state value.
const PERIOD_TOL: f64 = 1e-7;
/// Periods of the Lyapunov estimate.
const LYAP_PERIODS: usize = 300;

/// The rattle base of the cases: separated teeth do not damp each other.
const NO_BACKLASH_DAMPING: (&str, f64) = ("mesh_damping_in_backlash", 0.0);

/// A case of the scan around the issue's example point: backlash 0.2 mm, damping ratio,
/// mean torque [N·m], ripple [N·m], speed [rpm].
macro_rules! scan {
    ($name:expr, $settle:expr, $zeta:expr, $t0:expr, $ta:expr, $rpm:expr) => {
        (
            $name,
            $settle,
            &[
                NO_BACKLASH_DAMPING,
                ("backlash_mm", 0.2),
                ("shaft_damping_ratio", $zeta),
                ("torque_nm", $t0),
                ("fluct_torque_nm", $ta),
                ("speed_rpm", $rpm),
            ],
        )
    };
}

/// A point of the issue's 84-point rattle sweep (shaft damping ratio 0.02).
macro_rules! sweep_point {
    ($name:expr, $t0:expr, $ta:expr, $backlash:expr, $rpm:expr) => {
        (
            $name,
            90.0,
            &[
                NO_BACKLASH_DAMPING,
                ("shaft_damping_ratio", 0.02),
                ("torque_nm", $t0),
                ("fluct_torque_nm", $ta),
                ("backlash_mm", $backlash),
                ("speed_rpm", $rpm),
            ],
        )
    };
}

/// A case: name, settling time [s], overrides (name, value).
type HardCase = (&'static str, f64, &'static [(&'static str, f64)]);

/// The cases kept.
const CASES: &[HardCase] = &[
    // period 1, slow, teeth separating
    scan!("issue_example", 90.0, 0.005, 5.0, 34.0, 1500.0),
    scan!("rattle_z005_t10_ta10_4000", 90.0, 0.005, 10.0, 10.0, 4000.0),
    scan!("rattle_z005_t10_ta50_3500", 90.0, 0.005, 10.0, 50.0, 3500.0),
    scan!("rattle_z005_t10_ta20_3250", 90.0, 0.005, 10.0, 20.0, 3250.0),
    scan!("rattle_z005_t10_ta10_2750", 90.0, 0.005, 10.0, 10.0, 2750.0),
    scan!("rattle_z005_t5_ta20_3000", 90.0, 0.005, 5.0, 20.0, 3000.0),
    scan!("rattle_z005_t5_ta20_3500", 90.0, 0.005, 5.0, 20.0, 3500.0),
    sweep_point!("sweep_t5_ta20_b01_3500", 5.0, 20.0, 0.1, 3500.0),
    sweep_point!("sweep_t20_ta5_b01_3000", 20.0, 5.0, 0.1, 3000.0),
    // subharmonics
    sweep_point!("sweep_t5_ta20_b01_4000", 5.0, 20.0, 0.1, 4000.0),
    scan!("sub_z005_t5_ta34_2500", 90.0, 0.005, 5.0, 34.0, 2500.0),
    scan!("sub_z005_t5_ta50_3250", 90.0, 0.005, 5.0, 50.0, 3250.0),
    scan!("sub_z005_t2_ta20_1250", 90.0, 0.005, 2.0, 20.0, 1250.0),
    scan!("sub_z005_t2_ta10_2250", 90.0, 0.005, 2.0, 10.0, 2250.0),
    scan!("sub_z01_t5_ta10_2250", 180.0, 0.01, 5.0, 10.0, 2250.0),
    scan!("sub_z01_t5_ta50_3500", 90.0, 0.01, 5.0, 50.0, 3500.0),
    scan!("sub_z01_t5_ta70_3250", 90.0, 0.01, 5.0, 70.0, 3250.0),
    // quasi-periodic
    scan!("qp_z005_t5_ta34_3000", 90.0, 0.005, 5.0, 34.0, 3000.0),
    scan!("qp_z005_t5_ta20_4000", 90.0, 0.005, 5.0, 20.0, 4000.0),
    // chaotic
    scan!("chaos_z005_t5_ta10_2250", 90.0, 0.005, 5.0, 10.0, 2250.0),
    scan!("chaos_z005_t5_ta50_1500", 90.0, 0.005, 5.0, 50.0, 1500.0),
    scan!("chaos_z005_t5_ta70_1000", 90.0, 0.005, 5.0, 70.0, 1000.0),
    scan!("chaos_z005_t2_ta10_1500", 90.0, 0.005, 2.0, 10.0, 1500.0),
    scan!("chaos_z01_t5_ta20_3750", 90.0, 0.01, 5.0, 20.0, 3750.0),
];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("case") => {
            let settle_s: f64 = args[1].parse().expect("settle_s");
            let overrides: Vec<(String, f64)> = args[2..]
                .iter()
                .map(|a| {
                    let (k, v) = a.split_once('=').expect("name=value");
                    (k.to_string(), v.parse().expect("value"))
                })
                .collect();
            println!("{}", examine("adhoc", settle_s, &overrides));
        }
        Some("list") => {
            let only: Vec<&str> = args[1..].iter().map(String::as_str).collect();
            let entries: Vec<String> = CASES
                .par_iter()
                .filter(|(name, ..)| only.is_empty() || only.contains(name))
                .map(|(name, settle_s, overrides)| {
                    let overrides: Vec<(String, f64)> =
                        overrides.iter().map(|(k, v)| (k.to_string(), *v)).collect();
                    let entry = examine(name, *settle_s, &overrides);
                    eprintln!("{entry}");
                    entry
                })
                .collect();
            println!("[\n  {}\n]", entries.join(",\n  "));
        }
        _ => eprintln!("usage: hard_points list [NAME ...] | case SETTLE_S name=value ..."),
    }
}

/// One period from `y` (t from 0), the rigid rotation removed at the end; accumulates the
/// measures into `acc` when given and returns the range of each state value over the period
/// (angles as their departure from the rigid rotation).
fn period_step(
    d: &Derived<f64>,
    period: &Period,
    y: &mut State<f64>,
    mut acc: Option<&mut MeasureAccumulator<f64>>,
) -> [f64; N_STATE] {
    let sys = Driveline(d);
    let mut k1 = [0.0; N_STATE];
    let (mut lo, mut hi) = ([f64::INFINITY; N_STATE], [f64::NEG_INFINITY; N_STATE]);
    let gear_omega = period.gear_turn_rad / period.period_s;
    for k in 0..period.steps {
        let t = k as f64 * period.dt_s;
        let y_k = *y;
        let aux = rk4_step_f64(&sys, t, period.dt_s, y, &mut k1);
        if let Some(acc) = acc.as_deref_mut() {
            acc.add(t, &y_k, &k1, &aux, d.omega, d.half_backlash);
        }
        for i in 0..N_STATE {
            let v = match i {
                0..=3 => y_k[i] - d.omega * t,
                4..=6 => y_k[i] - gear_omega * t,
                _ => y_k[i],
            };
            lo[i] = lo[i].min(v);
            hi[i] = hi[i].max(v);
        }
    }
    period.unwind(y);
    std::array::from_fn(|i| hi[i] - lo[i])
}

/// Scale of each state value: the orbit's size for its kind (module docs).
fn kind_scales(range: &[f64; N_STATE]) -> [f64; N_STATE] {
    let group_max = |r: std::ops::Range<usize>| r.map(|i| range[i]).fold(0.0_f64, f64::max);
    let angle = range[THETA_P].max(1e-9);
    let translation = group_max(7..15).max(1e-12);
    let angle_rate = group_max(15..22).max(1e-9);
    let translation_rate = group_max(22..30).max(1e-12);
    std::array::from_fn(|i| match i {
        0..=6 | 30 => angle,
        7..=14 => translation,
        15..=21 => angle_rate,
        _ => translation_rate,
    })
}

/// Largest scaled difference of two states.
fn distance(a: &State<f64>, b: &State<f64>, scale: &[f64; N_STATE]) -> f64 {
    (0..N_STATE)
        .map(|i| ((a[i] - b[i]) / scale[i]).abs())
        .fold(0.0, f64::max)
}

/// The measures over `n` periods from `y`.
fn window(d: &Derived<f64>, period: &Period, y: &State<f64>, n: usize) -> Measures {
    let mut acc = MeasureAccumulator::new();
    let mut y = *y;
    for _ in 0..n {
        period_step(d, period, &mut y, Some(&mut acc));
    }
    acc.finish()
}

/// Largest relative difference of the measures, contact fractions aside.
fn measure_change(a: &Measures, b: &Measures) -> f64 {
    let (a, b) = (a.to_array(), b.to_array());
    (0..a.len())
        .filter(|&i| !MEASURE_NAMES[i].contains("contact"))
        .map(|i| (a[i] - b[i]).abs() / a[i].abs().max(1e-300))
        .fold(0.0, f64::max)
}

/// The dominant frequency of `x` (mean removed) in cycles per sample, in (0, 0.5].
fn dominant_frequency(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mut best = (0.0, 0.0);
    for m in 1..=5000 {
        let f = 0.5 * m as f64 / 5000.0;
        let (mut re, mut im) = (0.0, 0.0);
        for (k, v) in x.iter().enumerate() {
            let (s, c) = (2.0 * std::f64::consts::PI * f * k as f64).sin_cos();
            re += (v - mean) * c;
            im += (v - mean) * s;
        }
        let power = re * re + im * im;
        if power > best.1 {
            best = (f, power);
        }
    }
    best.0
}

/// Largest Lyapunov exponent [1/s] by Benettin's renormalisation each period, from `y`.
fn lyapunov(d: &Derived<f64>, period: &Period, y: &State<f64>, scale: &[f64; N_STATE]) -> f64 {
    let d0 = 1e-6;
    let mut a = *y;
    let mut b = *y;
    for i in 0..N_STATE {
        b[i] += d0 * scale[i] * if i % 2 == 0 { 1.0 } else { -0.7 };
    }
    let mut sum_log = 0.0;
    for _ in 0..LYAP_PERIODS {
        period_step(d, period, &mut a, None);
        period_step(d, period, &mut b, None);
        let dist = (0..N_STATE)
            .map(|i| ((b[i] - a[i]) / scale[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let norm = d0 * (N_STATE as f64).sqrt();
        sum_log += (dist / norm).ln();
        for i in 0..N_STATE {
            b[i] = a[i] + (b[i] - a[i]) * norm / dist;
        }
    }
    sum_log / (LYAP_PERIODS as f64 * period.period_s)
}

/// Examines one case and returns its JSON entry.
fn examine(name: &str, settle_s: f64, overrides: &[(String, f64)]) -> String {
    let started = std::time::Instant::now();
    let mut p = Params::default();
    for (k, v) in overrides {
        p.set(k, *v).unwrap_or_else(|e| panic!("{k}: {e}"));
    }
    p.validate(&Simulation::default()).expect("valid case");
    let d = Derived::new(&p);
    let period = Period::of(&p, 1e-5).expect("a period");
    let settle_periods = (settle_s / period.period_s).ceil() as usize;
    let mut y = initial_state(&d);
    // History of Poincaré samples: the last 128 of settling, then RECORD more.
    let mut history: Vec<State<f64>> = Vec::new();
    let mut range = [0.0; N_STATE];
    for k in 0..settle_periods + RECORD {
        range = period_step(&d, &period, &mut y, None);
        if k + 128 >= settle_periods {
            history.push(y);
        }
        assert!(y.iter().all(|v| v.is_finite()), "{name}: diverged");
    }
    let scale = kind_scales(&range);
    let last = history.len() - 1;
    // δ_n over the last 100 samples.
    let delta: Vec<f64> = (1..=MAX_MULTIPLE)
        .map(|n| {
            (last - 100..=last)
                .map(|k| distance(&history[k], &history[k - n], &scale))
                .fold(0.0, f64::max)
        })
        .collect();
    let settled_s = (settle_periods + RECORD) as f64 * period.period_s;
    let periodic = (1..=MAX_MULTIPLE).find(|&n| delta[n - 1] < PERIOD_TOL);
    let overrides_json: Vec<String> = overrides
        .iter()
        .map(|(k, v)| format!("\"{k}\": {v}"))
        .collect();
    let head = format!(
        "{{\"name\": \"{name}\", \"overrides\": {{{}}}, ",
        overrides_json.join(", ")
    );
    let delta_text = |upto: usize| {
        delta[..upto]
            .iter()
            .map(|v| format!("{v:.1e}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let entry = if let Some(n) = periodic {
        let truth = window(&d, &period, &history[last], n);
        let back = 100usize.div_ceil(n) * n;
        let earlier = window(&d, &period, &history[last - back], n);
        let accuracy = measure_change(&truth, &earlier);
        let moved = distance(&history[last], &history[last - back], &scale);
        let truth_json: Vec<String> = MEASURE_NAMES
            .iter()
            .zip(truth.to_array())
            .map(|(k, v)| format!("\"{k}\": {v:e}"))
            .collect();
        format!(
            "{head}\"label\": \"period\", \"period_multiple\": {n}, \"settled_s\": {settled_s:.3}, \
             \"truth\": {{{}}}, \"truth_accuracy\": {accuracy:.1e}, \"evidence\": \"delta_1..{n} \
             = {}; state moved {moved:.1e} (orbit-relative) over the last {back} periods; \
             settle_periods {settle_periods} + {RECORD}; T_p {:.6} s, {} steps\"}}",
            truth_json.join(", "),
            delta_text(n),
            period.period_s,
            period.steps
        )
    } else {
        let tail = &history[history.len() - RECORD..];
        let series = |f: &dyn Fn(&State<f64>) -> f64| tail.iter().map(f).collect::<Vec<f64>>();
        let omega_p = d.omega;
        let observables: [(&str, Vec<f64>); 3] = [
            ("thetaP", series(&|s| s[THETA_P])),
            ("zP", series(&|s| s[ZP])),
            ("thetaP_rate", series(&|s| s[15 + THETA_P] - omega_p)),
        ];
        let k_full: Vec<String> = observables
            .iter()
            .map(|(o, x)| format!("{o} {:.3}", zero_one_k(x).unwrap_or(f64::NAN)))
            .collect();
        // K of θP on the first and the last window of N samples.
        let k_windows: Vec<String> = [128, 192, 256]
            .iter()
            .map(|&n| {
                let x = &observables[0].1;
                let first = zero_one_k(&x[..n]).unwrap_or(f64::NAN);
                let last = zero_one_k(&x[x.len() - n..]).unwrap_or(f64::NAN);
                format!("N {n}: {first:.2}/{last:.2}")
            })
            .collect();
        let k_main = zero_one_k(&observables[0].1).unwrap_or(f64::NAN);
        let rotation = dominant_frequency(&observables[0].1);
        let lambda = lyapunov(&d, &period, &history[last], &scale);
        let label = if k_main >= 0.5 && lambda > 0.0 {
            "chaotic"
        } else if k_main <= 0.2 {
            "quasi_periodic"
        } else {
            "undecided"
        };
        format!(
            "{head}\"label\": \"{label}\", \"period_multiple\": null, \"settled_s\": \
             {settled_s:.3}, \"truth\": null, \"truth_accuracy\": null, \"evidence\": \"K (N \
             = {RECORD}) {}; K of thetaP on the first/last N samples {}; delta_1..16 = {}; dominant frequency of thetaP \
             samples {rotation:.4} per period; lambda {lambda:.1} 1/s over {LYAP_PERIODS} \
             periods; T_p {:.6} s\"}}",
            k_full.join(", "),
            k_windows.join(", "),
            delta_text(MAX_MULTIPLE),
            period.period_s
        )
    };
    eprintln!("{name}: {:.1} s", started.elapsed().as_secs_f64());
    entry
}
