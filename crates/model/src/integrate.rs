//! The scalar reference simulation of one parameter set: the driveline's [`rhs`](crate::rhs) stepped by
//! [`rk4_step`](crate::rk4::rk4_step) ([`crate::rk4`]), on the periodic steady state ([`crate::steady`]) or in the
//! fixed mode, feeding the window's samples to the measures.

use crate::driveline::{initial_state, Aux, Derived, State, N_STATE};
use crate::error::ModelError;
use crate::measures::{classify, MeasureAccumulator, Measures, Status};
use crate::orders::{OrderAccumulator, OrderAmplitudes, OrderList, Rotation};
use crate::params::{Params, Simulation};
use crate::rk4::{rk4_step_f64, state_is_sound, Driveline, OdeSystem, Ramped};
use crate::steady::{Next, Period, RunInfo, SteadyOptions, SteadySolver};

/// What one scalar simulation returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// `ok`, `not_settled`, `quasi_periodic`, `chaotic` (periodic mode), `transient` (fixed
    /// mode and run-ups), `implausible` ([`crate::measures::Plausibility`]), or `diverged`
    /// when a state or a measure became non-finite ([`classify`]).
    pub status: Status,
    /// The section-10 measures; `None` when the run diverged.
    pub measures: Option<Measures>,
    /// The order amplitudes of the window (docs/model.md §10c), for the orders the run was
    /// given; `None` when the run diverged.
    pub orders: Option<OrderAmplitudes>,
    /// How the answer was reached: steady-state error, periods, step and cost.
    pub info: RunInfo,
    /// The final state (the last window sample in the fixed mode, the state at the window's
    /// end with the rigid rotation removed in the periodic mode; the diverging step's state
    /// when diverged).
    pub final_state: State<f64>,
}

/// A sample of the trajectory, handed to an observer of [`simulate_observed`].
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Step index n; t = n·dt.
    pub step: u64,
    /// Time \[s\].
    pub t: f64,
    /// State at t.
    pub y: &'a State<f64>,
    /// Right-hand side f(t, y).
    pub dy: &'a State<f64>,
    /// Mesh displacement and force at (t, y).
    pub aux: Aux<f64>,
}

/// Simulates one parameter set with the scalar reference integrator, after validating it:
/// on the periodic steady state, or in the fixed mode when `periodic_steady_state` is 0.
/// The default orders ([`OrderList::default`]) are measured.
pub fn simulate(p: &Params, sim: &Simulation) -> Result<Outcome, ModelError> {
    run(p, sim, &OrderList::default(), None)
}

/// [`simulate`] measuring `orders`, handing the samples to `observe` (if any) as
/// [`simulate_observed`] does.
pub fn simulate_with(
    p: &Params,
    sim: &Simulation,
    orders: &OrderList,
    observe: Option<&mut dyn FnMut(&Sample<'_>)>,
) -> Result<Outcome, ModelError> {
    run(p, sim, orders, observe)
}

/// [`simulate`], handing samples to `observe` as they are computed; nothing is stored. In the
/// fixed mode every sample, t_n = n·dt for n = 0 … N_settle + N_w − 1; in the periodic mode
/// the window's, t_k = k·dt from the window's start.
pub fn simulate_observed(
    p: &Params,
    sim: &Simulation,
    mut observe: impl FnMut(&Sample<'_>),
) -> Result<Outcome, ModelError> {
    run(p, sim, &OrderList::default(), Some(&mut observe))
}

/// Validates `p` and runs it in its mode, observed or not.
fn run(
    p: &Params,
    sim: &Simulation,
    orders: &OrderList,
    observe: Option<&mut dyn FnMut(&Sample<'_>)>,
) -> Result<Outcome, ModelError> {
    p.validate(sim)?;
    let d = Derived::new(p);
    if sim.periodic() {
        let period = Period::of(p, sim.dt_s)?;
        return Ok(run_periodic(
            &d,
            &period,
            &SteadyOptions::of(sim),
            orders,
            observe,
        ));
    }
    Ok(match observe {
        Some(observe) => run_scalar_with(&d, sim, orders, observe),
        None => run_scalar_with(&d, sim, orders, |_| {}),
    })
}

/// The measures and order amplitudes a window accumulates, side by side.
struct Window {
    measures: MeasureAccumulator<f64>,
    orders: OrderAccumulator<f64>,
}

impl Window {
    fn new() -> Self {
        Self {
            measures: MeasureAccumulator::new(),
            orders: OrderAccumulator::new(),
        }
    }
}

/// Integrates one period from `y` (t from 0), adding every sample to `acc`. Returns false as
/// soon as a value becomes non-finite. An observer sees the samples as period `w` of the
/// window: time w·T_p + t, and the angles continuous over the window (the rigid rotation
/// removed at the end of each earlier period added back).
fn integrate_period(
    d: &Derived<f64>,
    period: &Period,
    y: &mut State<f64>,
    acc: &mut Window,
    rot: &Rotation<f64>,
    w: u64,
    mut observe: Option<&mut (dyn FnMut(&Sample<'_>) + '_)>,
) -> bool {
    use crate::driveline::idx::*;
    let sys = Driveline(d);
    let mut k1 = [0.0; N_STATE];
    let turns = w as f64;
    for k in 0..period.steps {
        let t = k as f64 * period.dt_s;
        let y_k = *y;
        let aux = rk4_step_f64(&sys, t, period.dt_s, y, &mut k1);
        if let Some(observe) = observe.as_mut() {
            let mut seen = y_k;
            for i in [THETA1, THETA3, THETA5, THETA_P] {
                seen[i] += turns * period.shaft_turn_rad;
            }
            for i in [THETA_G, THETA_L, THETA_R] {
                seen[i] += turns * period.gear_turn_rad;
            }
            observe(&Sample {
                step: w * period.steps + k,
                t: turns * period.period_s + t,
                y: &seen,
                dy: &k1,
                aux,
            });
        }
        acc.measures
            .add(t, &y_k, &k1, &aux, d.omega, d.half_backlash);
        acc.orders.add(rot, t, &y_k, &k1, &aux, d.omega);
        if !state_is_sound(d, y, &k1) {
            return false;
        }
    }
    true
}

/// The scalar periodic-steady-state run of already-derived constants (docs/model.md §7b):
/// the search for the orbit, then the window. `observe` sees the window's samples only.
pub fn run_periodic(
    d: &Derived<f64>,
    period: &Period,
    options: &SteadyOptions,
    orders: &OrderList,
    mut observe: Option<&mut dyn FnMut(&Sample<'_>)>,
) -> Outcome {
    let rot = orders.rotation(d, period.dt_s);
    let y0 = initial_state(d);
    let mut solver = SteadySolver::new(d, period, &y0, *options);
    // the search's own start (the harmonic-balance orbit, or y0)
    let mut x = solver.window_start();
    let mut steps = 0u64;

    let diverged = |solver: &SteadySolver, steps: u64, y: State<f64>| Outcome {
        status: Status::Diverged,
        measures: None,
        orders: None,
        info: solver.info(period, steps),
        final_state: y,
    };
    let mut acc;
    let mut y;
    'search: loop {
        acc = Window::new();
        y = x;
        loop {
            steps += period.steps;
            if !integrate_period(d, period, &mut y, &mut acc, &rot, 0, None) {
                return diverged(&solver, steps, y);
            }
            period.unwind(&mut y);
            match solver.after_period(&y, &acc.measures.finish()) {
                Next::Period(next) => {
                    x = next;
                    break;
                }
                Next::Extend => {}
                Next::Finish => break 'search,
            }
        }
    }
    // The window: the n periods just measured (n = 1 but for a subharmonic), then
    // (window_periods − 1)·n more. An observer sees the whole window, so for one the first n
    // periods are integrated again (bitwise the same, not counted in the cost).
    let n = solver.window_len() as u64;
    if let Some(observe) = observe.as_mut() {
        acc = Window::new();
        y = solver.window_start();
        for w in 0..n {
            integrate_period(d, period, &mut y, &mut acc, &rot, w, Some(&mut **observe));
            period.unwind(&mut y);
        }
    }
    for w in n..u64::from(options.window_periods.max(1)) * n {
        steps += period.steps;
        if !integrate_period(d, period, &mut y, &mut acc, &rot, w, observe.as_deref_mut()) {
            return diverged(&solver, steps, y);
        }
        period.unwind(&mut y);
    }
    let (status, measures) = classify(d, solver.status(), acc.measures.finish());
    Outcome {
        status,
        orders: measures.map(|_| acc.orders.finish(orders.len())),
        measures,
        info: solver.info(period, steps),
        final_state: y,
    }
}

/// The scalar fixed-mode run of already-derived constants (no validation), measuring the
/// default orders.
pub fn run_scalar(d: &Derived<f64>, sim: &Simulation, observe: impl FnMut(&Sample<'_>)) -> Outcome {
    run_scalar_with(d, sim, &OrderList::default(), observe)
}

/// [`run_scalar`] measuring `orders` (their phase from the window's first sample). A run-up
/// (`ramp_accel` > 0) is stepped by [`Ramped`]; its torsion and speed fluctuation are measured
/// about the pinion's quasi-static motion on the ramp ([`Ramped::pinion_reference`]; docs/model.md
/// §10), its other measures and its orders describe the whole ramp (read a run-up by its
/// order tracking).
pub fn run_scalar_with(
    d: &Derived<f64>,
    sim: &Simulation,
    orders: &OrderList,
    observe: impl FnMut(&Sample<'_>),
) -> Outcome {
    if d.ramp_accel > 0.0 {
        let ramped = Ramped {
            d,
            start_s: sim.settle_s,
        };
        fixed_run(&ramped, Some(&ramped), d, sim, orders, observe)
    } else {
        fixed_run(&Driveline(d), None, d, sim, orders, observe)
    }
}

/// The fixed-mode time loop of [`run_scalar_with`] over the system `sys`; `ramp` is the
/// run-up's ramp, the rotation its torsion and speed fluctuation are measured about (`None`:
/// the uniform rotation at Ω).
fn fixed_run<S: OdeSystem<f64, N_STATE, Aux = Aux<f64>>>(
    sys: &S,
    ramp: Option<&Ramped<'_>>,
    d: &Derived<f64>,
    sim: &Simulation,
    orders: &OrderList,
    mut observe: impl FnMut(&Sample<'_>),
) -> Outcome {
    let dt = sim.dt_s;
    let settle = sim.settle_steps();
    let total = settle + sim.window_steps();
    let rot = orders.rotation(d, dt);
    let mut y = initial_state(d);
    let mut k1 = [0.0; N_STATE];
    let mut acc = Window::new();
    for n in 0..total {
        let t = n as f64 * dt;
        let y_n = y;
        // The last sample needs f(t, y) only; its step would not be used.
        let aux = if n + 1 < total {
            rk4_step_f64(sys, t, dt, &mut y, &mut k1)
        } else {
            sys.eval(t, &y, &mut k1)
        };
        observe(&Sample {
            step: n,
            t,
            y: &y_n,
            dy: &k1,
            aux,
        });
        if n >= settle {
            match ramp {
                Some(r) => {
                    let (angle, speed) = r.pinion_reference(t);
                    acc.measures
                        .add_about(angle, speed, &y_n, &k1, &aux, d.half_backlash)
                }
                None => acc
                    .measures
                    .add(t, &y_n, &k1, &aux, d.omega, d.half_backlash),
            }
            acc.orders.add(&rot, t, &y_n, &k1, &aux, d.omega);
        }
        if !state_is_sound(d, &y, &k1) {
            return Outcome {
                status: Status::Diverged,
                measures: None,
                orders: None,
                info: RunInfo::fixed(dt, n + 1),
                final_state: y,
            };
        }
    }
    let (status, measures) = classify(d, Status::Transient, acc.measures.finish());
    Outcome {
        status,
        orders: measures.map(|_| acc.orders.finish(orders.len())),
        measures,
        info: RunInfo::fixed(dt, total),
        final_state: y,
    }
}
