//! Study of the periodic steady-state search: per period, the solver's estimate against the
//! error to a plainly settled reference. `cargo run --release --example steady_study -- name=value ...`
use drivesweep_model::rk4::Driveline;
use drivesweep_model::steady::{Next, Period, SteadyOptions, SteadySolver, STEADY_MEASURES};
use drivesweep_model::{initial_state, rk4_step, Case, Derived, MeasureAccumulator, N_STATE};

fn period_measures(d: &Derived<f64>, per: &Period, y: &mut [f64; N_STATE]) -> [f64; 12] {
    let sys = Driveline(d);
    let mut k1 = [0.0; N_STATE];
    let mut acc = MeasureAccumulator::<f64>::new();
    for k in 0..per.steps {
        let t = k as f64 * per.dt_s;
        let yk = *y;
        let aux = rk4_step(&sys, t, per.dt_s, y, &mut k1);
        acc.add(t, &yk, &k1, &aux, d.omega, d.half_backlash);
    }
    per.unwind(y);
    acc.finish().to_array()
}

fn err(a: &[f64; 12], b: &[f64; 12]) -> f64 {
    STEADY_MEASURES
        .iter()
        .map(|&i| ((a[i] - b[i]) / b[i]).abs())
        .fold(0.0, f64::max)
}

fn main() {
    let mut case = Case::default();
    let mut plain_periods = 3000;
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').unwrap();
        if k == "plain" {
            plain_periods = v.parse().unwrap();
            continue;
        }
        case.set(k, v.parse().unwrap()).unwrap();
    }
    case.validate().unwrap();
    let d = Derived::new(&case.params);
    let per = Period::of(&case.params, case.simulation.dt_s).unwrap();
    // reference: plain settling
    let mut y = initial_state(&d);
    let mut reference = [0.0; 12];
    let mut prev = [0.0; 12];
    let mut history = Vec::new();
    for n in 0..plain_periods {
        reference = period_measures(&d, &per, &mut y);
        history.push(reference);
        if n > 10 && err(&reference, &prev) < 1e-13 {
            eprintln!("plain settled at {n}");
            break;
        }
        prev = reference;
    }
    eprintln!("reference {:?}", reference);
    for tol in [1e-4, 1e-6] {
        let n = history.iter().position(|m| err(m, &reference) < tol);
        println!("plain settling: error below {tol:e} after {n:?} periods");
    }
    if let Ok(k) = std::env::var("RRE") {
        // Reduced-rank extrapolation: 5 plain periods, then cycles of k plain periods whose
        // differences are extrapolated (min ‖Σγ_j u_j‖, Σγ_j = 1), for comparison.
        let k: usize = k.parse().unwrap();
        let mut x = initial_state(&d);
        let mut periods = 0;
        for _ in 0..5 {
            period_measures(&d, &per, &mut x);
            periods += 1;
        }
        for cycle in 0..6 {
            let mut iterates = vec![x];
            for _ in 0..k {
                let mut y = *iterates.last().unwrap();
                period_measures(&d, &per, &mut y);
                iterates.push(y);
                periods += 1;
            }
            let u: Vec<[f64; N_STATE]> = iterates
                .windows(2)
                .map(|w| std::array::from_fn(|i| w[1][i] - w[0][i]))
                .collect();
            let scale: Vec<f64> = (0..N_STATE)
                .map(|i| u.iter().map(|v| v[i].abs()).fold(1e-300, f64::max))
                .collect();
            // normal equations of the constrained least squares: [G 1; 1ᵀ 0]
            let n = u.len();
            let mut a = faer::Mat::<f64>::zeros(n + 1, n + 1);
            let mut b = faer::Mat::<f64>::zeros(n + 1, 1);
            for i in 0..n {
                for j in 0..n {
                    a[(i, j)] = (0..N_STATE)
                        .map(|c| u[i][c] * u[j][c] / (scale[c] * scale[c]))
                        .sum();
                }
                a[(i, n)] = 1.0;
                a[(n, i)] = 1.0;
            }
            b[(n, 0)] = 1.0;
            use faer::linalg::solvers::Solve;
            let g = a.partial_piv_lu().solve(&b);
            x = std::array::from_fn(|c| (0..n).map(|j| g[(j, 0)] * iterates[j][c]).sum());
            let mut y = x;
            let m = period_measures(&d, &per, &mut y);
            println!(
                "RRE({k}) cycle {cycle}: {} periods (+1 to measure), true error {:.2e}",
                periods,
                err(&m, &reference)
            );
        }
        return;
    }
    let opts = SteadyOptions {
        tol: 1e-9,
        max_settle_periods: std::env::var("MAXP")
            .map(|v| v.parse().unwrap())
            .unwrap_or(60),
        window_periods: 1,
        floquet: false,
        harmonic_start: std::env::var("HB").is_ok_and(|v| v == "1"),
    };
    let y0 = initial_state(&d);
    let t = std::time::Instant::now();
    let mut solver = SteadySolver::new(&d, &per, &y0, opts);
    eprintln!("preconditioner and start {:?}", t.elapsed());
    let mut x = solver.window_start();
    loop {
        let mut y = x;
        let m = period_measures(&d, &per, &mut y);
        let mm = drivesweep_model::Measures {
            reducer_torsion_deg: m[0],
            reducer_planar_m: m[1],
            gear_planar_m: m[2],
            support_accel_y_peak_ms2: m[3],
            support_accel_z_peak_ms2: m[4],
            support_accel_rms_ms2: m[5],
            mesh_force_mean_n: m[6],
            mesh_force_amp_n: m[7],
            dte_rms_m: m[8],
            contact_loss_frac: m[9],
            backside_contact_frac: m[10],
            pinion_speed_fluct_rpm: m[11],
        };
        let next = solver.after_period(&y, &mm);
        println!(
            "period {:3}  true {:9.2e}  est {:9.2e}  torsion {:.9e}",
            solver.settle_periods(),
            err(&m, &reference),
            solver.steady_error(),
            m[0]
        );
        match next {
            Next::Period(n) => x = n,
            // a subharmonic's window goes on from the period's end (this study compares
            // single periods only)
            Next::Extend => x = y,
            Next::Finish => break,
        }
    }
}
