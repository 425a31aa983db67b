//! Where the periods of a steady-state search go: per window, the residual ‖P(x) − x‖, the
//! step taken, the distance to the orbit, the measures' change, the solver's estimate and the
//! true error against a tightly settled orbit (docs/model.md §7b).
//!
//! `cargo run --release --example periods_study -- name=value ...`
//! (`plain=N`: periods of plain settling for the measures' reference, default 1500)
use drivesweep_model::motion::weighted_norm;
use drivesweep_model::rk4::Driveline;
use drivesweep_model::steady::{Next, Period, SteadyOptions, SteadySolver, STEADY_MEASURES};
use drivesweep_model::{
    initial_state, rk4_step, Case, Derived, MeasureAccumulator, Measures, State, N_STATE,
};

fn period(d: &Derived<f64>, per: &Period, y: &mut State<f64>) -> Measures {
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
    acc.finish()
}

fn err(a: &[f64; 12], b: &[f64; 12]) -> f64 {
    STEADY_MEASURES
        .iter()
        .map(|&i| ((a[i] - b[i]) / b[i]).abs())
        .fold(0.0, f64::max)
}

fn diff(a: &State<f64>, b: &State<f64>) -> f64 {
    weighted_norm(&std::array::from_fn(|i| a[i] - b[i]))
}

/// Runs the solver from the §7 start, calling `each` with (start, end, measures, next) of
/// every window, and returns the final window's start.
fn search(
    d: &Derived<f64>,
    per: &Period,
    opts: SteadyOptions,
    mut each: impl FnMut(&SteadySolver, &State<f64>, &State<f64>, &Measures, Option<&State<f64>>),
) -> State<f64> {
    let y0 = initial_state(d);
    let t = std::time::Instant::now();
    let mut solver = SteadySolver::new(d, per, &y0, opts);
    eprintln!("preconditioner and start {:?}", t.elapsed());
    let mut x = solver.window_start();
    loop {
        let mut y = x;
        let m = period(d, per, &mut y);
        let next = solver.after_period(&y, &m);
        match next {
            Next::Period(n) => {
                each(&solver, &x, &y, &m, Some(&n));
                x = n;
            }
            Next::Extend => {
                each(&solver, &x, &y, &m, None);
                x = y;
            }
            Next::Finish => {
                each(&solver, &x, &y, &m, None);
                return x;
            }
        }
    }
}

/// The periodic response by harmonic balance with the averaged Jacobian Ā as the operator:
/// z(t) = Σ_k Z_k e^{ikωt}, `iterations` corrections δZ_k = (ikω − Ā)⁻¹·R_k of the residual
/// R(t) = rhs(t, y_r + z) − y_r' − z' at `samples` phases, harmonics k < `harmonics`;
/// returns y0 + z(0) after each iteration.
fn hb_start(
    d: &Derived<f64>,
    per: &Period,
    y0: &State<f64>,
    samples: usize,
    harmonics: usize,
    iterations: usize,
) -> Vec<State<f64>> {
    use drivesweep_model::driveline::idx::*;
    use faer::linalg::solvers::Solve;
    use faer::Mat;
    let a = drivesweep_model::steady::averaged_jacobian(d, per, y0);
    let rate = drivesweep_model::driveline::rigid_rotation_rates(d);
    let n = N_STATE;
    let w = std::f64::consts::TAU / per.period_s;
    // the operators, factored once
    let mut lus = Vec::new();
    for k in 0..harmonics {
        if k == 0 {
            let mut b = Mat::<f64>::from_fn(n, n, |i, j| -a[(i, j)]);
            for j in 0..n {
                b[(ETA, j)] = 0.0;
            }
            b[(ETA, ETA)] = 1.0;
            b[(ETA, THETA1)] = 1.0;
            lus.push(b.partial_piv_lu());
            continue;
        }
        let kw = k as f64 * w;
        let b = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| {
            let (bi, bj) = (i / n, j / n);
            let (ii, jj) = (i % n, j % n);
            let eye = if ii == jj { kw } else { 0.0 };
            match (bi, bj) {
                (0, 0) | (1, 1) => -a[(ii, jj)],
                (0, 1) => -eye,
                _ => eye,
            }
        });
        lus.push(b.partial_piv_lu());
    }
    // Z_k as (re, im)
    let mut zr = vec![[0.0; N_STATE]; harmonics];
    let mut zi = vec![[0.0; N_STATE]; harmonics];
    let mut out = Vec::new();
    for _ in 0..iterations {
        let res: Vec<State<f64>> = (0..samples)
            .map(|j| {
                let t = per.period_s * j as f64 / samples as f64;
                let mut z = [0.0; N_STATE];
                let mut zd = [0.0; N_STATE];
                for k in 0..harmonics {
                    let f = if k == 0 { 1.0 } else { 2.0 };
                    let (c, s) = ((k as f64 * w * t).cos(), (k as f64 * w * t).sin());
                    let kw = k as f64 * w;
                    for i in 0..n {
                        z[i] += f * (zr[k][i] * c - zi[k][i] * s);
                        zd[i] += f * kw * (-zr[k][i] * s - zi[k][i] * c);
                    }
                }
                let y: State<f64> = std::array::from_fn(|i| y0[i] + rate[i] * t + z[i]);
                let mut dy = [0.0; N_STATE];
                drivesweep_model::rhs(d, t, &y, &mut dy);
                std::array::from_fn(|i| dy[i] - rate[i] - zd[i])
            })
            .collect();
        for k in 0..harmonics {
            let mut re = [0.0; N_STATE];
            let mut im = [0.0; N_STATE];
            for (j, fj) in res.iter().enumerate() {
                let ph = std::f64::consts::TAU * ((k * j) % samples) as f64 / samples as f64;
                for i in 0..n {
                    re[i] += fj[i] * ph.cos() / samples as f64;
                    im[i] -= fj[i] * ph.sin() / samples as f64;
                }
            }
            if k == 0 {
                let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| re[i]);
                rhs[(ETA, 0)] = 0.0;
                let sol = lus[0].solve(&rhs);
                for i in 0..n {
                    zr[0][i] += sol[(i, 0)];
                }
                continue;
            }
            let rhs = Mat::<f64>::from_fn(2 * n, 1, |i, _| if i < n { re[i] } else { im[i - n] });
            let sol = lus[k].solve(&rhs);
            for i in 0..n {
                zr[k][i] += sol[(i, 0)];
                zi[k][i] += sol[(i + n, 0)];
            }
        }
        let z0: State<f64> = std::array::from_fn(|i| {
            (0..harmonics)
                .map(|k| if k == 0 { zr[k][i] } else { 2.0 * zr[k][i] })
                .sum()
        });
        out.push(std::array::from_fn(|i| y0[i] + z0[i]));
    }
    out
}

fn main() {
    let mut case = Case::default();
    let mut plain_periods = 1500;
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
    if std::env::var("HBONLY").is_ok() {
        let y0 = initial_state(&d);
        let a = drivesweep_model::steady::averaged_jacobian(&d, &per, &y0);
        let t = std::time::Instant::now();
        for _ in 0..200 {
            std::hint::black_box(drivesweep_model::precondition::harmonic::harmonic_start(
                &d, &per, &y0, &a,
            ));
        }
        println!("harmonic start {:?}", t.elapsed() / 200);
        return;
    }
    let tight = SteadyOptions {
        tol: 1e-13,
        max_settle_periods: 200,
        window_periods: 1,
        floquet: false,
        harmonic_start: true,
    };
    let orbit = search(&d, &per, tight, |_, _, _, _, _| {});
    let mut y = orbit;
    let truth = period(&d, &per, &mut y).to_array();
    eprintln!("orbit residual {:.2e}", diff(&y, &orbit));
    if plain_periods > 0 {
        let mut y = initial_state(&d);
        let mut m = period(&d, &per, &mut y);
        for _ in 1..plain_periods {
            m = period(&d, &per, &mut y);
        }
        eprintln!(
            "plain settling for {plain_periods} periods: {:.2e} from the orbit's measures, state {:.2e}",
            err(&m.to_array(), &truth),
            diff(&y, &orbit)
        );
    }
    let y0 = initial_state(&d);
    eprintln!("start: distance {:.3e}", diff(&y0, &orbit));
    let hb_list: Vec<(usize, usize)> = std::env::var("HB")
        .map(|v| {
            v.split(',')
                .map(|p| {
                    let (a, b) = p.split_once('/').unwrap();
                    (a.parse().unwrap(), b.parse().unwrap())
                })
                .collect()
        })
        .unwrap_or_default();
    let hb_iters: usize = std::env::var("HBIT")
        .map(|v| v.parse().unwrap())
        .unwrap_or(4);
    for (samples, harmonics) in hb_list {
        for (it, x) in hb_start(&d, &per, &y0, samples, harmonics, hb_iters)
            .iter()
            .enumerate()
        {
            let mut y = *x;
            period(&d, &per, &mut y);
            eprintln!(
                "hb {samples}/{harmonics} iteration {}: distance {:.3e}, residual {:.3e}",
                it + 1,
                diff(x, &orbit),
                diff(&y, x)
            );
        }
    }
    if std::env::var("TIMING").is_ok() {
        use faer::linalg::solvers::DenseSolveCore;
        let y0 = initial_state(&d);
        let reps = 200;
        let t = std::time::Instant::now();
        let mut a = faer::Mat::<f64>::zeros(1, 1);
        for _ in 0..reps {
            a = drivesweep_model::steady::averaged_jacobian(&d, &per, &y0);
        }
        let tj = t.elapsed() / reps;
        let t = std::time::Instant::now();
        let mut m = a.clone();
        for _ in 0..reps {
            m = drivesweep_model::steady::expm(&(&a * faer::Scale(per.period_s)));
        }
        let te = t.elapsed() / reps;
        let t = std::time::Instant::now();
        for _ in 0..reps {
            let _ = modified(&m).partial_piv_lu().inverse();
        }
        let ti = t.elapsed() / reps;
        let t = std::time::Instant::now();
        for _ in 0..reps {
            let mut y = y0;
            let mut dy = [0.0; N_STATE];
            for _ in 0..1056 {
                drivesweep_model::rhs(&d, 0.001, &y, &mut dy);
                y[0] += 1e-9;
            }
        }
        let tr = t.elapsed() / reps;
        let t = std::time::Instant::now();
        for _ in 0..reps {
            let mut y = y0;
            period(&d, &per, &mut y);
        }
        let tp = t.elapsed() / reps;
        let t = std::time::Instant::now();
        for _ in 0..reps {
            let _ = drivesweep_model::precondition::harmonic::harmonic_start(&d, &per, &y0, &a);
        }
        let th = t.elapsed() / reps;
        println!("jacobian {tj:?} (1056 rhs alone {tr:?}), expm {te:?}, inverse {ti:?}, harmonic start {th:?}; one scalar period {tp:?}");
        return;
    }
    if std::env::var("MONO").is_ok() {
        mono_study(&d, &per, &orbit);
        return;
    }
    if let Ok(v) = std::env::var("BROYDEN") {
        broyden_study(&d, &per, &orbit, &truth, v == "hb");
        return;
    }
    let opts = SteadyOptions::of(&case.simulation);
    let mut n = 0;
    println!(
        "{:>3} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9} {:>6}",
        "win",
        "residual",
        "step",
        "dist",
        "true_err",
        "estimate",
        "change",
        "L_obs",
        "L_true",
        "cos"
    );
    let mut prev: Option<([f64; 12], State<f64>)> = None;
    search(&d, &per, opts, |s, x, y, m, next| {
        n += 1;
        let step: State<f64> = match next {
            Some(nx) => std::array::from_fn(|i| nx[i] - x[i]),
            None => [f64::NAN; N_STATE],
        };
        let m = m.to_array();
        let (change, l_obs, cos) = match &prev {
            Some((pm, ps)) => {
                let c = err(pm, &m);
                let dot: f64 = (0..N_STATE)
                    .map(|i| ps[i] * step[i] / scale(i) / scale(i))
                    .sum();
                (
                    c,
                    c / weighted_norm(ps),
                    dot / weighted_norm(ps) / weighted_norm(&step),
                )
            }
            None => (f64::NAN, f64::NAN, f64::NAN),
        };
        let dist = diff(x, &orbit);
        let e = err(&m, &truth);
        println!(
            "{n:3} {:10.3e} {:10.3e} {:10.3e} {:10.3e} {:10.3e} {:10.3e} {:9.2e} {:9.2e} {:6.3}",
            diff(y, x),
            weighted_norm(&step),
            dist,
            e,
            s.steady_error(),
            change,
            l_obs,
            e / dist,
            cos
        );
        if std::env::var("DETAIL").is_ok() {
            let per_measure: Vec<String> = STEADY_MEASURES
                .iter()
                .map(|&i| format!("{:.1e}", ((m[i] - truth[i]) / truth[i]).abs()))
                .collect();
            let mut comps: Vec<(f64, usize)> = (0..N_STATE)
                .map(|i| (((x[i] - orbit[i]) / scale(i)).abs(), i))
                .collect();
            comps.sort_by(|a, b| b.0.total_cmp(&a.0));
            println!("      measures {}", per_measure.join(" "));
            println!(
                "      error comps {:?}",
                &comps[..5]
                    .iter()
                    .map(|(v, i)| format!("{i}:{v:.1e}"))
                    .collect::<Vec<_>>()
            );
        }
        prev = Some((m, step));
    });
}

fn scale(i: usize) -> f64 {
    match i {
        0..=6 | 30 => 1e-6,
        7..=14 => 1e-9,
        15..=21 => 1e-3,
        _ => 1e-6,
    }
}

/// Quasi-Newton steps with the averaged preconditioner, updated by good Broyden (in the
/// weighted coordinates) after every window, from y0 or the harmonic-balance start.
fn broyden_study(d: &Derived<f64>, per: &Period, orbit: &State<f64>, truth: &[f64; 12], hb: bool) {
    use drivesweep_model::driveline::idx::{ETA, THETA1};
    use drivesweep_model::steady::{averaged_jacobian, expm};
    let y0 = initial_state(d);
    let a = averaged_jacobian(d, per, &y0);
    let m = expm(&(&a * faer::Scale(per.period_s)));
    let mut b = faer::Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| {
        f64::from(u8::from(i == j)) - m[(i, j)]
    });
    for j in 0..N_STATE {
        b[(ETA, j)] = 0.0;
    }
    b[(ETA, ETA)] = 1.0;
    b[(ETA, THETA1)] = 1.0;
    use faer::linalg::solvers::DenseSolveCore;
    let h = b.partial_piv_lu().inverse();
    for update in [false] {
        // scaled: ĥ = W⁻¹ H W
        let mut hh =
            faer::Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| h[(i, j)] / scale(i) * scale(j));
        let (hs, hk, hi) = std::env::var("HBSTART")
            .map(|v| {
                let p: Vec<usize> = v.split('/').map(|x| x.parse().unwrap()).collect();
                (p[0], p[1], p[2])
            })
            .unwrap_or((128, 40, 4));
        let mut x = if hb {
            *hb_start(d, per, &y0, hs, hk, hi).last().unwrap()
        } else {
            y0
        };
        let mut last: Option<(State<f64>, State<f64>)> = None; // (scaled step, scaled F̂)
        println!("broyden {update}");
        for k in 0..8 {
            let mut y = x;
            let mm = period(d, per, &mut y).to_array();
            let mut r: State<f64> = std::array::from_fn(|i| y[i] - x[i]);
            r[ETA] = 0.0;
            let f: State<f64> = std::array::from_fn(|i| -r[i] / scale(i));
            if let (true, Some((dx, fprev))) = (update, last) {
                let df: State<f64> = std::array::from_fn(|i| f[i] - fprev[i]);
                let hdf: State<f64> =
                    std::array::from_fn(|i| (0..N_STATE).map(|j| hh[(i, j)] * df[j]).sum());
                let v: State<f64> =
                    std::array::from_fn(|j| (0..N_STATE).map(|i| dx[i] * hh[(i, j)]).sum());
                let den: f64 = (0..N_STATE).map(|i| v[i] * df[i]).sum();
                for i in 0..N_STATE {
                    for j in 0..N_STATE {
                        hh[(i, j)] += (dx[i] - hdf[i]) * v[j] / den;
                    }
                }
            }
            let step: State<f64> =
                std::array::from_fn(|i| -(0..N_STATE).map(|j| hh[(i, j)] * f[j]).sum::<f64>());
            println!(
                "  window {}: dist {:.3e} residual {:.3e} err {:.3e} step {:.3e}",
                k + 1,
                diff(&x, orbit),
                weighted_norm(&r),
                err(&mm, truth),
                step.iter().map(|v| v * v).sum::<f64>().sqrt()
            );
            last = Some((step, f));
            x = std::array::from_fn(|i| x[i] + step[i] * scale(i));
        }
    }
}

/// The averaged Jacobian over `n` phases, either along the rigid rotation from `y0` or along
/// the states `path` (n of them, at phases j·T/n).
fn jac(
    d: &Derived<f64>,
    per: &Period,
    y0: &State<f64>,
    n: usize,
    path: Option<&[State<f64>]>,
) -> faer::Mat<f64> {
    use drivesweep_model::driveline::idx::*;
    let mut a = faer::Mat::<f64>::zeros(N_STATE, N_STATE);
    let gear_speed = d.omega * d.lambda_p / d.lambda_g;
    let (mut f0, mut f1) = ([0.0; N_STATE], [0.0; N_STATE]);
    for j in 0..n {
        let t = per.period_s * j as f64 / n as f64;
        let y = match path {
            Some(p) => p[j],
            None => {
                let mut y = *y0;
                for i in [THETA1, THETA3, THETA5, THETA_P] {
                    y[i] += d.omega * t;
                }
                for i in [THETA_G, THETA_L, THETA_R] {
                    y[i] += gear_speed * t;
                }
                y
            }
        };
        drivesweep_model::rhs(d, t, &y, &mut f0);
        for col in 0..N_STATE {
            let h = match col {
                0..=6 => 1e-7,
                7..=14 => 1e-10,
                15..=21 => 1e-5,
                _ => 1e-7,
            };
            let mut yp = y;
            yp[col] += h;
            drivesweep_model::rhs(d, t, &yp, &mut f1);
            for row in 0..N_STATE {
                a[(row, col)] += (f1[row] - f0[row]) / h / n as f64;
            }
        }
    }
    a
}

fn modified(m: &faer::Mat<f64>) -> faer::Mat<f64> {
    use drivesweep_model::driveline::idx::{ETA, THETA1};
    let mut b = faer::Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| {
        f64::from(u8::from(i == j)) - m[(i, j)]
    });
    for j in 0..N_STATE {
        b[(ETA, j)] = 0.0;
    }
    b[(ETA, ETA)] = 1.0;
    b[(ETA, THETA1)] = 1.0;
    b
}

fn top(values: &[faer::c64], k: usize) -> String {
    let mut v: Vec<(f64, f64, f64)> = values
        .iter()
        .map(|c| (c.re.hypot(c.im), c.re, c.im))
        .collect();
    v.sort_by(|a, b| b.0.total_cmp(&a.0));
    v[..k]
        .iter()
        .map(|(a, re, im)| format!("{a:.3e}({re:+.2e}{im:+.2e}i)"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn product_monodromy(
    d: &Derived<f64>,
    per: &Period,
    y0: &State<f64>,
    pieces: usize,
    per_piece: usize,
) -> faer::Mat<f64> {
    // the Jacobian samples at pieces·per_piece phases; piece p averages its own
    let n = pieces * per_piece;
    let mut m = faer::Mat::<f64>::identity(N_STATE, N_STATE);
    let all = jac_samples(d, per, y0, n);
    for p in 0..pieces {
        let mut a = faer::Mat::<f64>::zeros(N_STATE, N_STATE);
        for q in 0..per_piece {
            a += &all[p * per_piece + q] * faer::Scale(1.0 / per_piece as f64);
        }
        let e = drivesweep_model::steady::expm(&(&a * faer::Scale(per.period_s / pieces as f64)));
        m = &e * &m;
    }
    m
}

fn jac_samples(d: &Derived<f64>, per: &Period, y0: &State<f64>, n: usize) -> Vec<faer::Mat<f64>> {
    // phase j at (j + 0.5)·T/n
    (0..n)
        .map(|j| {
            let mut dd = *d;
            let _ = &mut dd;
            let t = per.period_s * (j as f64 + 0.5) / n as f64;
            jac_at(d, y0, t)
        })
        .collect()
}

fn jac_at(d: &Derived<f64>, y0: &State<f64>, t: f64) -> faer::Mat<f64> {
    use drivesweep_model::driveline::idx::*;
    let gear_speed = d.omega * d.lambda_p / d.lambda_g;
    let mut y = *y0;
    for i in [THETA1, THETA3, THETA5, THETA_P] {
        y[i] += d.omega * t;
    }
    for i in [THETA_G, THETA_L, THETA_R] {
        y[i] += gear_speed * t;
    }
    let mut a = faer::Mat::<f64>::zeros(N_STATE, N_STATE);
    let (mut f0, mut f1) = ([0.0; N_STATE], [0.0; N_STATE]);
    drivesweep_model::rhs(d, t, &y, &mut f0);
    for col in 0..N_STATE {
        let h = match col {
            0..=6 => 1e-7,
            7..=14 => 1e-10,
            15..=21 => 1e-5,
            _ => 1e-7,
        };
        let mut yp = y;
        yp[col] += h;
        drivesweep_model::rhs(d, t, &yp, &mut f1);
        for row in 0..N_STATE {
            a[(row, col)] = (f1[row] - f0[row]) / h;
        }
    }
    a
}

fn mono_study(d: &Derived<f64>, per: &Period, orbit: &State<f64>) {
    {
        use faer::linalg::solvers::DenseSolveCore;
        let y0 = initial_state(d);
        let m_true = drivesweep_model::steady::monodromy(d, per, orbit);
        let b_true = modified(&m_true);
        for (pieces, per_piece) in [
            (1, 32),
            (2, 16),
            (4, 8),
            (8, 4),
            (16, 2),
            (32, 1),
            (64, 1),
            (128, 1),
        ] {
            let m = product_monodromy(d, per, &y0, pieces, per_piece);
            let h = modified(&m).partial_piv_lu().inverse();
            let e = faer::Mat::<f64>::identity(N_STATE, N_STATE) - &h * &b_true;
            println!(
                "product {pieces}x{per_piece} E: {}",
                top(&e.eigenvalues().unwrap(), 4)
            );
        }
    }
    use faer::linalg::solvers::DenseSolveCore;
    let y0 = initial_state(d);
    let m_true = drivesweep_model::steady::monodromy(d, per, orbit);
    println!("true M: {}", top(&m_true.eigenvalues().unwrap(), 6));
    let b_true = modified(&m_true);
    // the orbit's states at phases
    let path = |n: usize| -> Vec<State<f64>> {
        let sys = Driveline(d);
        let mut y = *orbit;
        let mut k1 = [0.0; N_STATE];
        let every = per.steps as usize / n;
        let mut out = Vec::new();
        let gear_speed = d.omega * d.lambda_p / d.lambda_g;
        for k in 0..per.steps as usize {
            if k % every == 0 && out.len() < n {
                out.push(y);
            }
            let t = k as f64 * per.dt_s;
            rk4_step(&sys, t, per.dt_s, &mut y, &mut k1);
        }
        let _ = gear_speed;
        out
    };
    for (label, n, along) in [
        ("rigid 8", 8, false),
        ("rigid 16", 16, false),
        ("rigid 32", 32, false),
        ("rigid 64", 64, false),
        ("rigid 200", 200, false),
        ("orbit 32", 32, true),
        ("orbit 200", 200, true),
    ] {
        let p = along.then(|| path(n));
        let a = jac(d, per, &y0, n, p.as_deref());
        let m = drivesweep_model::steady::expm(&(&a * faer::Scale(per.period_s)));
        let h = modified(&m).partial_piv_lu().inverse();
        // E = I − H·b_true in the weighted coordinates (same spectrum)
        let e = faer::Mat::<f64>::identity(N_STATE, N_STATE) - &h * &b_true;
        let norm = (0..N_STATE)
            .map(|j| {
                (0..N_STATE)
                    .map(|i| (a[(i, j)] * per.period_s).abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max);
        println!(
            "{label:10} |AT|_1 {norm:.3e} M̃: {}",
            top(&m.eigenvalues().unwrap(), 3)
        );
        println!("{label:10} E: {}", top(&e.eigenvalues().unwrap(), 4));
    }
}
