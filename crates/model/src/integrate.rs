//! Classical fixed-step RK4 (Kutta 1901; e.g. Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! Table 1.2), written over [`Real`], and the scalar reference simulation.
//!
//! The integrator knows nothing of Cardan joints: it steps any right-hand side `f(t, y, dy)`
//! of a fixed-size state. The simulation drives it with the driveline's [`rhs`], feeding the
//! window's samples to the measures.

use crate::driveline::{initial_state, rhs, Aux, Derived, State, N_STATE};
use crate::error::ModelError;
use crate::measures::{classify, MeasureAccumulator, Measures, Status};
use crate::orders::{OrderAccumulator, OrderAmplitudes, OrderList, Rotation};
use crate::params::Params;
use crate::real::Real;
use crate::steady::{Next, Period, SteadyOptions, SteadySolver};

/// A first-order system dy/dt = f(t, y) of `N` values, evaluated over the number type `T`.
///
/// Implementations mark [`OdeSystem::eval`] `#[inline(always)]`, so that a SIMD kernel compiled
/// with wider target features inlines the whole step (a closure would not inherit them).
pub trait OdeSystem<T: Real, const N: usize> {
    /// What an evaluation returns besides the derivative.
    type Aux;
    /// Writes f(t, y) into `dy`.
    fn eval(&self, t: T, y: &[T; N], dy: &mut [T; N]) -> Self::Aux;
}

/// The driveline of [`rhs`] as an [`OdeSystem`].
#[derive(Debug, Clone, Copy)]
pub struct Driveline<'a, T>(pub &'a Derived<T>);

impl<T: Real> OdeSystem<T, N_STATE> for Driveline<'_, T> {
    type Aux = Aux<T>;
    #[inline(always)]
    fn eval(&self, t: T, y: &State<T>, dy: &mut State<T>) -> Aux<T> {
        rhs(self.0, t, y, dy)
    }
}

/// The driveline during a run-up (docs/model.md §4b): [`rhs`] with the governor's reference
/// speed Ω(t) rising linearly from Ω0 after `ramp_start_s` for `ramp_duration_s` at
/// `ramp_accel`, then held, and the motor ripple at the phase n_e·θ_ref(t) + φ_f of the
/// reference angle θ_ref = ∫Ω dt. Scalar only: the batch path has no run-ups.
#[derive(Debug, Clone, Copy)]
pub struct Ramped<'a>(pub &'a Derived<f64>);

impl Ramped<'_> {
    /// Time into the ramp, clamped to it, and time past its end \[s\].
    fn phases(&self, t: f64) -> (f64, f64) {
        let d = self.0;
        let into = (t - d.ramp_start_s).clamp(0.0, d.ramp_duration_s);
        let past = (t - d.ramp_start_s - d.ramp_duration_s).max(0.0);
        (into, past)
    }

    /// The reference speed Ω(t) [rad/s].
    pub fn omega(&self, t: f64) -> f64 {
        self.0.omega + self.0.ramp_accel * self.phases(t).0
    }

    /// The reference angle θ_ref(t) = ∫₀ᵗ Ω dt \[rad\].
    pub fn angle(&self, t: f64) -> f64 {
        let d = self.0;
        let (into, past) = self.phases(t);
        d.omega * t + 0.5 * d.ramp_accel * into * into + d.ramp_accel * d.ramp_duration_s * past
    }
}

impl OdeSystem<f64, N_STATE> for Ramped<'_> {
    type Aux = Aux<f64>;
    #[inline(always)]
    fn eval(&self, t: f64, y: &State<f64>, dy: &mut State<f64>) -> Aux<f64> {
        let mut d = *self.0;
        d.omega = self.omega(t);
        // fluct_omega·t + fluct_phase = n_e·θ_ref(t) + φ_f
        d.fluct_phase =
            self.0.fluct_phase + self.0.fluct_order * self.angle(t) - self.0.fluct_omega * t;
        rhs(&d, t, y, dy)
    }
}

/// One RK4 step of size `h` from `(t, y)`, writing y(t + h) into `y`. The first stage's
/// derivative f(t, y) is left in `k1` (the window's accelerations are those).
///
/// The four stages are one loop around one evaluation, so the right-hand side is inlined once
/// per kernel rather than four times: the same arithmetic in the same order as the four
/// stages written out (bitwise the same step), at a quarter of the code the compiler
/// optimises for every lane width.
#[inline(always)]
pub fn rk4_step<T: Real, const N: usize, S: OdeSystem<T, N>>(
    sys: &S,
    t: T,
    h: T,
    y: &mut [T; N],
    k1: &mut [T; N],
) -> S::Aux {
    let half = h * T::splat(0.5);
    let sixth = h * T::splat(1.0 / 6.0);
    let two = T::splat(2.0);
    let mut tmp = [T::splat(0.0); N];
    let mut acc = [T::splat(0.0); N];
    let mut k = [T::splat(0.0); N];
    let mut first = None;
    for stage in 0..4 {
        let (at, from) = match stage {
            0 => (t, &*y),
            1 | 2 => (t + half, &tmp),
            _ => (t + h, &tmp),
        };
        let aux = sys.eval(at, from, &mut k);
        match stage {
            0 => {
                *k1 = k;
                acc = k;
                for i in 0..N {
                    tmp[i] = y[i] + half * k[i];
                }
                first = Some(aux);
            }
            1 => {
                for i in 0..N {
                    acc[i] += two * k[i];
                    tmp[i] = y[i] + half * k[i];
                }
            }
            2 => {
                for i in 0..N {
                    acc[i] += two * k[i];
                    tmp[i] = y[i] + h * k[i];
                }
            }
            _ => {
                for i in 0..N {
                    y[i] += sixth * (acc[i] + k[i]);
                }
            }
        }
    }
    first.expect("stage 0 ran")
}

/// Largest |angle| \[rad\] a sound state may hold in θ1, θ3, θ5 and the mesh phase ψ = N1·θP,
/// the arguments of the joints' and the mesh's `sin`/`cos`: below it the batch's kernels
/// reduce their argument exactly and agree with libm to about an ulp (beyond 2²⁰·π/2 ≈ 1.6e6
/// their error grows with |x|, and past 2⁵⁰ they return NaN where libm does not).
pub const MAX_ANGLE_RAD: f64 = 1.0e6;

/// Whether the state `y` and its derivative `dy` after a step are sound, lane by lane: every
/// value finite, and θ1, θ3, θ5 and ψ = N1·θP within ±[`MAX_ANGLE_RAD`]. The one divergence
/// test of the scalar and the batch paths, value by value (a sum of finite values may
/// overflow, so no sums), so both stop a point at the same step.
#[inline(always)]
pub fn state_is_sound<T: Real>(d: &Derived<T>, y: &State<T>, dy: &State<T>) -> T::Mask {
    use crate::driveline::idx::*;
    let limit = T::splat(MAX_ANGLE_RAD);
    let mut ok = (d.n1 * y[THETA_P]).abs().lt(limit);
    for i in [THETA1, THETA3, THETA5] {
        ok = T::mask_and(ok, y[i].abs().lt(limit));
    }
    for i in 0..N_STATE {
        ok = T::mask_and(ok, T::mask_and(y[i].is_finite(), dy[i].is_finite()));
    }
    ok
}

/// What one scalar simulation returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// `ok`, `not_settled` (periodic mode), `implausible` ([`crate::measures::Plausibility`]),
    /// or `diverged` when a state or a measure became non-finite ([`classify`]).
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

/// How one point's answer was reached (the dataset columns beside the measures).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInfo {
    /// Periodic mode: estimated largest relative error of the measures (contact fractions
    /// aside) against the exact orbit \[-\], infinite while no estimate exists; `None` in
    /// the fixed mode.
    pub steady_error: Option<f64>,
    /// Periodic mode: periods integrated before the window; `None` in the fixed mode.
    pub settle_periods: Option<u32>,
    /// The RK4 step used \[s\]: T_p/ceil(T_p/dt_s) in the periodic mode, dt_s in the fixed one.
    pub dt_used_s: f64,
    /// RK4 steps the point cost (settling and window).
    pub set_steps: u64,
}

impl RunInfo {
    /// The information of a fixed-mode run of `steps` steps of `dt_s`.
    pub fn fixed(dt_s: f64, steps: u64) -> Self {
        Self {
            steady_error: None,
            settle_periods: None,
            dt_used_s: dt_s,
            set_steps: steps,
        }
    }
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
pub fn simulate(p: &Params) -> Result<Outcome, ModelError> {
    run(p, &OrderList::default(), None)
}

/// [`simulate`] measuring `orders`, handing the samples to `observe` (if any) as
/// [`simulate_observed`] does.
pub fn simulate_with(
    p: &Params,
    orders: &OrderList,
    observe: Option<&mut dyn FnMut(&Sample<'_>)>,
) -> Result<Outcome, ModelError> {
    run(p, orders, observe)
}

/// [`simulate`], handing samples to `observe` as they are computed; nothing is stored. In the
/// fixed mode every sample, t_n = n·dt for n = 0 … N_settle + N_w − 1; in the periodic mode
/// the window's, t_k = k·dt from the window's start.
pub fn simulate_observed(
    p: &Params,
    mut observe: impl FnMut(&Sample<'_>),
) -> Result<Outcome, ModelError> {
    run(p, &OrderList::default(), Some(&mut observe))
}

/// Validates `p` and runs it in its mode, observed or not.
fn run(
    p: &Params,
    orders: &OrderList,
    observe: Option<&mut dyn FnMut(&Sample<'_>)>,
) -> Result<Outcome, ModelError> {
    p.validate()?;
    let d = Derived::new(p);
    if p.periodic_steady_state != 0.0 {
        let period = Period::of(p)?;
        return Ok(run_periodic(
            &d,
            &period,
            &SteadyOptions::of(p),
            orders,
            observe,
        ));
    }
    Ok(match observe {
        Some(observe) => run_scalar_with(&d, p, orders, observe),
        None => run_scalar_with(&d, p, orders, |_| {}),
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
        let aux = rk4_step(&sys, t, period.dt_s, y, &mut k1);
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
    let mut x = y0;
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
    loop {
        acc = Window::new();
        y = x;
        steps += period.steps;
        if !integrate_period(d, period, &mut y, &mut acc, &rot, 0, None) {
            return diverged(&solver, steps, y);
        }
        period.unwind(&mut y);
        match solver.after_period(&y, &acc.measures.finish()) {
            Next::Period(next) => x = next,
            Next::Finish => break,
        }
    }
    // The window: the period just measured, then window_periods − 1 more. An observer sees
    // the whole window, so for one the first period is integrated again (bitwise the same,
    // not counted in the cost).
    if let Some(observe) = observe.as_mut() {
        acc = Window::new();
        y = x;
        integrate_period(d, period, &mut y, &mut acc, &rot, 0, Some(&mut **observe));
        period.unwind(&mut y);
    }
    for w in 1..u64::from(options.window_periods.max(1)) {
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
pub fn run_scalar(d: &Derived<f64>, p: &Params, observe: impl FnMut(&Sample<'_>)) -> Outcome {
    run_scalar_with(d, p, &OrderList::default(), observe)
}

/// [`run_scalar`] measuring `orders` (their phase from the window's first sample). A run-up
/// (`ramp_accel` > 0) is stepped by [`Ramped`]; its section-10 measures and orders describe
/// the whole ramp (read a run-up by its order tracking instead).
pub fn run_scalar_with(
    d: &Derived<f64>,
    p: &Params,
    orders: &OrderList,
    observe: impl FnMut(&Sample<'_>),
) -> Outcome {
    if d.ramp_accel > 0.0 {
        fixed_run(&Ramped(d), d, p, orders, observe)
    } else {
        fixed_run(&Driveline(d), d, p, orders, observe)
    }
}

/// The fixed-mode time loop of [`run_scalar_with`] over the system `sys`.
fn fixed_run<S: OdeSystem<f64, N_STATE, Aux = Aux<f64>>>(
    sys: &S,
    d: &Derived<f64>,
    p: &Params,
    orders: &OrderList,
    mut observe: impl FnMut(&Sample<'_>),
) -> Outcome {
    let dt = p.dt_s;
    let settle = p.settle_steps();
    let total = settle + p.window_steps();
    let rot = orders.rotation(d, dt);
    let mut y = initial_state(d);
    let mut k1 = [0.0; N_STATE];
    let mut acc = Window::new();
    for n in 0..total {
        let t = n as f64 * dt;
        let y_n = y;
        // The last sample needs f(t, y) only; its step would not be used.
        let aux = if n + 1 < total {
            rk4_step(sys, t, dt, &mut y, &mut k1)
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
            acc.measures
                .add(t, &y_n, &k1, &aux, d.omega, d.half_backlash);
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
    let (status, measures) = classify(d, Status::Ok, acc.measures.finish());
    Outcome {
        status,
        orders: measures.map(|_| acc.orders.finish(orders.len())),
        measures,
        info: RunInfo::fixed(dt, total),
        final_state: y,
    }
}
