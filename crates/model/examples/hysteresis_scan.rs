//! Exploration of hysteresis in speed sweeps: a speed path followed up (each speed started
//! from the orbit of the previous, lower speed) and down (from the previous, higher speed's
//! orbit), through [`continued_start`], to find speeds where the two land on different
//! motions (coexisting orbits, jumps of a bent resonance peak).
//!
//! ```sh
//! # natural frequencies of a set
//! cargo run --release -p drivesweep-model --example hysteresis_scan -- modes name=value ...
//! # up and down sweeps; every --vary adds a family (cartesian product), one path pair each
//! cargo run --release -p drivesweep-model --example hysteresis_scan -- scan \
//!     --speeds 2500:4000:100 [--vary torque_nm=5,10] [--cold] name=value ...
//! # one speed of a path: the up and down answers, each restarted from its own orbit
//! cargo run --release -p drivesweep-model --example hysteresis_scan -- verify \
//!     --speeds 3000,3100,3200 --at 3100 name=value ...
//! ```
//!
//! Found (crates/model/tests/continuation.rs pins it): torque_nm=20 shaft_damping_ratio=0.01
//! backlash_mm=0.2 mesh_phase_deg=180 (`probe` shows why the phase: a start with the teeth
//! apart at t = 0 makes the averaged preconditioner, built at the start, mesh-free, and the
//! first step diverges) — up and down differ at 2825–2975 rpm, both `ok` at 2950 and 2975:
//!
//! ```sh
//! hysteresis_scan scan --speeds 2600:3100:25 --cold --vary torque_nm=15,20 \
//!     mesh_phase_deg=180 shaft_damping_ratio=0.01 backlash_mm=0.2        # about 70 s
//! hysteresis_scan probe --speeds 3000,3050 torque_nm=20 shaft_damping_ratio=0.01 backlash_mm=0.2
//! ```
//!
//! Speeds are `lo:hi:step` or a comma list. Every pair of paths of one wave (the k-th point
//! of every path) runs in one batch call, so the two cores share the work.

use drivesweep_model::batch::{simulate_validated_from, validate_batch, BatchOptions, SetOutcome};
use drivesweep_model::continuation::continued_start;
use drivesweep_model::rk4::Driveline;
use drivesweep_model::steady::{Preconditioner, STEADY_MEASURES};
use drivesweep_model::{
    initial_state, modes, rhs, rk4_step, Case, Derived, Params, Period, State, N_STATE,
};

/// A family: its label and its case (the speed is set per point).
struct Family {
    label: String,
    case: Case,
}

fn parse_speeds(s: &str) -> Vec<f64> {
    if let Some((lo, rest)) = s.split_once(':') {
        let (hi, step) = rest.split_once(':').expect("lo:hi:step");
        let (lo, hi, step): (f64, f64, f64) = (
            lo.parse().unwrap(),
            hi.parse().unwrap(),
            step.parse().unwrap(),
        );
        let n = ((hi - lo) / step).round() as usize;
        (0..=n).map(|k| lo + k as f64 * step).collect()
    } else {
        s.split(',').map(|x| x.parse().unwrap()).collect()
    }
}

struct Args {
    speeds: Vec<f64>,
    at: Option<f64>,
    cold: bool,
    families: Vec<Family>,
    base: Vec<(String, f64)>,
}

/// Sets `name` in `case`; `mesh_phase_deg` sets the phases of the first harmonics of the
/// transmission error and of the mesh stiffness ripple together (a shift of the mesh cycle
/// against the shaft-order excitations).
fn set(case: &mut Case, name: &str, v: f64) {
    if name == "mesh_phase_deg" {
        case.set("te_phase_1_deg", v).unwrap();
        case.set("mesh_ripple_phase_1_deg", v).unwrap();
    } else {
        case.set(name, v).unwrap();
    }
}

fn parse(args: &[String]) -> Args {
    let mut speeds = Vec::new();
    let mut at = None;
    let mut cold = false;
    let mut vary: Vec<(String, Vec<f64>)> = Vec::new();
    let mut base: Vec<(String, f64)> = Vec::new();
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--speeds" => {
                speeds = parse_speeds(&args[i + 1]);
                i += 1;
            }
            "--at" => {
                at = Some(args[i + 1].parse().unwrap());
                i += 1;
            }
            "--cold" => cold = true,
            "--vary" => {
                let (k, v) = args[i + 1].split_once('=').expect("name=v1,v2");
                vary.push((k.into(), v.split(',').map(|x| x.parse().unwrap()).collect()));
                i += 1;
            }
            a => {
                let (k, v) = a.split_once('=').expect("name=value");
                base.push((k.into(), v.parse().unwrap()));
            }
        }
        i += 1;
    }
    let mut base_case = Case::default();
    base_case.simulation.floquet = 1.0;
    for (k, v) in &base {
        set(&mut base_case, k, *v);
    }
    let mut families = vec![Family {
        label: String::new(),
        case: base_case,
    }];
    for (k, values) in &vary {
        families = families
            .into_iter()
            .flat_map(|f| {
                values.iter().map(move |v| {
                    let mut case = f.case;
                    set(&mut case, k, *v);
                    Family {
                        label: format!("{} {k}={v}", f.label).trim().to_string(),
                        case,
                    }
                })
            })
            .collect();
    }
    Args {
        speeds,
        at,
        cold,
        families,
        base,
    }
}

fn at_speed(case: &Case, rpm: f64) -> Params {
    let mut c = *case;
    c.set("speed_rpm", rpm).unwrap();
    c.params
}

/// Runs one batch of (params, start) with the families' shared simulation setting.
fn run(points: &[(Params, Option<State<f64>>)], case: &Case) -> Vec<SetOutcome> {
    let sets: Vec<Params> = points.iter().map(|p| p.0).collect();
    let starts: Vec<Option<State<f64>>> = points.iter().map(|p| p.1).collect();
    let setting = match validate_batch(&sets, &case.simulation) {
        Ok(s) => s,
        Err((i, e)) => panic!("set {i} ({} rpm): {e}", sets[i].speed_rpm),
    };
    // Small chunks, so that both cores get lane groups.
    let per_core = sets.len().div_ceil(rayon::current_num_threads().max(1));
    let options = BatchOptions {
        chunk_sets: per_core.clamp(1, 64),
        ..BatchOptions::default()
    };
    simulate_validated_from(&sets, &starts, &setting, &options)
}

/// The start of `to` continued from the outcome `prev` at `from`.
fn next_start(prev: &SetOutcome, from: &Params, to: &Params) -> Option<State<f64>> {
    prev.orbit
        .map(|y| continued_start(&y, &Derived::new(from), &Derived::new(to)))
}

/// Up and down paths of every family over `speeds`: (up, down) outcomes per family, each in
/// ascending speed order.
fn sweep(fams: &[Family], speeds: &[f64]) -> Vec<(Vec<SetOutcome>, Vec<SetOutcome>)> {
    let n = speeds.len();
    let mut up: Vec<Vec<SetOutcome>> = vec![Vec::new(); fams.len()];
    let mut down: Vec<Vec<SetOutcome>> = vec![Vec::new(); fams.len()];
    for k in 0..n {
        let t0 = std::time::Instant::now();
        let mut points = Vec::new();
        for (f, fam) in fams.iter().enumerate() {
            let p_up = at_speed(&fam.case, speeds[k]);
            let s_up = if k == 0 {
                None
            } else {
                next_start(
                    up[f].last().unwrap(),
                    &at_speed(&fam.case, speeds[k - 1]),
                    &p_up,
                )
            };
            let p_dn = at_speed(&fam.case, speeds[n - 1 - k]);
            let s_dn = if k == 0 {
                None
            } else {
                next_start(
                    down[f].last().unwrap(),
                    &at_speed(&fam.case, speeds[n - k]),
                    &p_dn,
                )
            };
            points.push((p_up, s_up));
            points.push((p_dn, s_dn));
        }
        let out = run(&points, &fams[0].case);
        for f in 0..fams.len() {
            up[f].push(out[2 * f]);
            down[f].push(out[2 * f + 1]);
        }
        eprintln!(
            "wave {k}: {} and {} rpm, {:.1} s",
            speeds[k],
            speeds[n - 1 - k],
            t0.elapsed().as_secs_f64()
        );
    }
    up.into_iter()
        .zip(down.into_iter().map(|mut d| {
            d.reverse();
            d
        }))
        .collect()
}

fn status(o: &SetOutcome) -> String {
    let n = o.info.period_multiple.map_or("-".into(), |n| n.to_string());
    let fl = o
        .info
        .floquet
        .map_or("-".into(), |f| format!("{:.3}", f.max_abs));
    format!("{:<14} {:>2} {:>6}", o.status.as_str(), n, fl)
}

fn amp(o: &SetOutcome) -> f64 {
    o.measures.map_or(f64::NAN, |m| m.mesh_force_amp_n)
}

fn closs(o: &SetOutcome) -> f64 {
    o.measures.map_or(f64::NAN, |m| m.contact_loss_frac)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

/// The largest relative difference of the steady measures of two outcomes.
fn measure_diff(a: &SetOutcome, b: &SetOutcome) -> f64 {
    match (a.measures, b.measures) {
        (Some(x), Some(y)) => {
            let (x, y) = (x.to_array(), y.to_array());
            STEADY_MEASURES
                .iter()
                .filter(|&&i| x[i] != 0.0 || y[i] != 0.0)
                .map(|&i| rel(x[i], y[i]))
                .fold(0.0, f64::max)
        }
        _ => f64::NAN,
    }
}

fn line(o: &SetOutcome) -> String {
    format!(
        "{} {:>9.1} {:>6.3} {:>8}",
        status(o),
        amp(o),
        closs(o),
        o.info.set_steps
    )
}

fn scan(a: &Args) {
    let results = sweep(&a.families, &a.speeds);
    let colds: Vec<Vec<SetOutcome>> = if a.cold {
        a.families
            .iter()
            .map(|f| {
                let pts: Vec<_> = a
                    .speeds
                    .iter()
                    .map(|&s| (at_speed(&f.case, s), None))
                    .collect();
                run(&pts, &f.case)
            })
            .collect()
    } else {
        Vec::new()
    };
    println!("base: {:?}", a.base);
    for (f, (up, down)) in results.iter().enumerate() {
        println!("\nfamily: {}", a.families[f].label);
        println!(
            "{:>6} | {:<14} {:>2} {:>6} {:>9} {:>6} {:>8} | {:<14} {:>2} {:>6} {:>9} {:>6} {:>8} | {:>7}{}",
            "rpm", "up", "n", "|mu|", "F_amp", "loss", "steps", "down", "n", "|mu|", "F_amp",
            "loss", "steps", "d_amp", if a.cold { " | cold" } else { "" }
        );
        for (k, s) in a.speeds.iter().enumerate() {
            let d = rel(amp(&up[k]), amp(&down[k]));
            let mark = if d > 0.1 { " *" } else { "  " };
            let cold = if a.cold {
                format!(" | {}", line(&colds[f][k]))
            } else {
                String::new()
            };
            println!(
                "{s:>6} | {} | {} | {:>7.3}{mark}{cold}",
                line(&up[k]),
                line(&down[k]),
                d
            );
        }
    }
}

fn verify(a: &Args) {
    let at = a.at.expect("--at speed");
    let k = a
        .speeds
        .iter()
        .position(|&s| s == at)
        .expect("--at is one of the speeds");
    for fam in &a.families {
        let results = sweep(std::slice::from_ref(fam), &a.speeds);
        let (up, down) = &results[0];
        let (u, d) = (up[k], down[k]);
        let p = at_speed(&fam.case, at);
        let dp = Derived::new(&p);
        let again = |o: &SetOutcome| o.orbit.map(|y| continued_start(&y, &dp, &dp));
        let out = run(&[(p, again(&u)), (p, again(&d)), (p, None)], &fam.case);
        println!("family {} at {at} rpm", fam.label);
        let names = ["up", "up again", "down", "down again", "cold"];
        let all = [u, out[0], d, out[1], out[2]];
        for (name, o) in names.iter().zip(all.iter()) {
            println!(
                "{name:>10}: {} err {:.1e} settle {:?}",
                line(o),
                o.info.steady_error.unwrap_or(f64::NAN),
                o.info.settle_periods
            );
            if let Some(m) = o.measures {
                println!("            {:?}", m.to_array());
            }
        }
        println!(
            "up vs up again {:.2e}, down vs down again {:.2e}, up vs down {:.3}",
            measure_diff(&u, &out[0]),
            measure_diff(&d, &out[1]),
            measure_diff(&u, &d)
        );
        if let (Some(x), Some(y)) = (u.orbit, d.orbit) {
            let dist = x
                .iter()
                .zip(y.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!("max |orbit_up - orbit_down| = {dist:e}");
        }
    }
}

/// The weighted norm of the engine's steady-state search (docs/model.md §7b): each value
/// over a typical size of its kind.
fn wnorm(v: &State<f64>) -> f64 {
    v.iter()
        .enumerate()
        .map(|(i, x)| {
            let scale = match i {
                0..=6 | 30 => 1e-6,
                7..=14 => 1e-9,
                15..=21 => 1e-3,
                _ => 1e-6,
            };
            (x / scale).powi(2)
        })
        .sum::<f64>()
        .sqrt()
}

/// One period of the Poincaré map from `y` (rigid rotation removed).
fn poincare(d: &Derived<f64>, per: &Period, y: &State<f64>) -> State<f64> {
    let sys = Driveline(d);
    let mut y = *y;
    let mut k1 = [0.0; N_STATE];
    for k in 0..per.steps {
        rk4_step(&sys, k as f64 * per.dt_s, per.dt_s, &mut y, &mut k1);
    }
    per.unwind(&mut y);
    y
}

/// Why a continued start may fail: the teeth at the start and the first quasi-Newton step
/// of the averaged preconditioner built at the start (as the solver does) and at the §7
/// initial condition.
fn probe(a: &Args) {
    let (sa, sb) = (a.speeds[0], a.speeds[1]);
    for fam in &a.families {
        let (pa, pb) = (at_speed(&fam.case, sa), at_speed(&fam.case, sb));
        let o = run(&[(pa, None)], &fam.case)[0];
        println!("family {}: cold {sa} rpm: {}", fam.label, line(&o));
        let (da, db) = (Derived::new(&pa), Derived::new(&pb));
        let starts = [
            ("continued", continued_start(&o.orbit.unwrap(), &da, &db)),
            ("initial", initial_state(&db)),
        ];
        let per = Period::of(&pb, fam.case.simulation.dt_s).unwrap();
        for (name, y0) in starts {
            let mut f = [0.0; N_STATE];
            let gap: Vec<f64> = (0..32)
                .map(|j| {
                    let t = per.period_s * j as f64 / 32.0;
                    let mut y = y0;
                    for i in 0..4 {
                        y[i] += db.omega * t;
                    }
                    for i in 4..7 {
                        y[i] += db.omega * db.lambda_p / db.lambda_g * t;
                    }
                    rhs(&db, t, &y, &mut f).mesh_disp / db.half_backlash
                })
                .collect();
            let in_contact = gap.iter().filter(|g| g.abs() > 1.0).count();
            let y1 = poincare(&db, &per, &y0);
            let r: State<f64> = std::array::from_fn(|i| y1[i] - y0[i]);
            for (pre_name, pre_at) in [("start", y0), ("initial", initial_state(&db))] {
                let pre = Preconditioner::new(&db, &per, &pre_at);
                let s = pre.step(&r);
                let x: State<f64> = std::array::from_fn(|i| y0[i] + s[i]);
                let y2 = poincare(&db, &per, &x);
                let r2: State<f64> = std::array::from_fn(|i| y2[i] - x[i]);
                println!(
                    "  start {name:<9} x_n/b in [{:.2}, {:.2}], {in_contact}/32 in contact; |r| {:.3e}; preconditioner at {pre_name:<7}: |s| {:.3e}, next |r| {:.3e}",
                    gap.iter().cloned().fold(f64::INFINITY, f64::min),
                    gap.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                    wnorm(&r),
                    wnorm(&s),
                    wnorm(&r2)
                );
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("modes") => {
            let a = parse(&args[1..]);
            let m = modes(&a.families[0].case.params).unwrap();
            for (i, f) in m.frequencies_hz.iter().enumerate() {
                println!("mode {i:>2}: {f:>10.2} Hz  (order 2 at {:>8.0} rpm, mesh order {} at {:>8.0} rpm)",
                    f * 30.0, a.families[0].case.params.pinion_teeth, f * 60.0 / a.families[0].case.params.pinion_teeth);
            }
        }
        Some("scan") => scan(&parse(&args[1..])),
        Some("verify") => verify(&parse(&args[1..])),
        Some("probe") => probe(&parse(&args[1..])),
        _ => eprintln!("usage: hysteresis_scan modes|scan|verify|probe [--speeds S] [--vary k=v,..] [--at rpm] [--cold] name=value ..."),
    }
}
