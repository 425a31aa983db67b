//! Classical fixed-step RK4 (Kutta 1901; e.g. Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! Table 1.2), written over [`Real`], and the scalar reference simulation.
//!
//! The integrator knows nothing of Cardan joints: it steps any right-hand side `f(t, y, dy)`
//! of a fixed-size state. The simulation drives it with the driveline's [`rhs`], feeding the
//! window's samples to the measures.

use crate::driveline::{initial_state, rhs, Aux, Derived, State, N_STATE};
use crate::error::ModelError;
use crate::measures::{MeasureAccumulator, Measures, Status};
use crate::params::Params;
use crate::real::Real;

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

/// One RK4 step of size `h` from `(t, y)`, writing y(t + h) into `y`. The first stage's
/// derivative f(t, y) is left in `k1` (the window's accelerations are those).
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
    let aux = sys.eval(t, y, k1);
    let mut tmp = [T::splat(0.0); N];
    let mut acc = *k1;
    let mut k = [T::splat(0.0); N];
    for i in 0..N {
        tmp[i] = y[i] + half * k1[i];
    }
    sys.eval(t + half, &tmp, &mut k);
    for i in 0..N {
        acc[i] += two * k[i];
        tmp[i] = y[i] + half * k[i];
    }
    sys.eval(t + half, &tmp, &mut k);
    for i in 0..N {
        acc[i] += two * k[i];
        tmp[i] = y[i] + h * k[i];
    }
    sys.eval(t + h, &tmp, &mut k);
    for i in 0..N {
        y[i] += sixth * (acc[i] + k[i]);
    }
    aux
}

/// What one scalar simulation returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// `ok`, or `diverged` when a state became non-finite.
    pub status: Status,
    /// The section-10 measures; `None` when the run diverged.
    pub measures: Option<Measures>,
    /// The final state (the last window sample; the diverging step's state when diverged).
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

/// Simulates one validated parameter set with the scalar reference integrator.
pub fn simulate(p: &Params) -> Result<Outcome, ModelError> {
    simulate_observed(p, |_| {})
}

/// [`simulate`], handing every sample (t_n = n·dt for n = 0 … N_settle + N_w − 1) to
/// `observe` as it is computed; nothing is stored.
pub fn simulate_observed(
    p: &Params,
    observe: impl FnMut(&Sample<'_>),
) -> Result<Outcome, ModelError> {
    p.validate()?;
    let d = Derived::new(p);
    Ok(run_scalar(&d, p, observe))
}

/// The scalar run of already-derived constants (no validation).
pub fn run_scalar(d: &Derived<f64>, p: &Params, mut observe: impl FnMut(&Sample<'_>)) -> Outcome {
    let dt = p.dt_s;
    let settle = p.settle_steps();
    let total = settle + p.window_steps();
    let mut y = initial_state(d);
    let mut k1 = [0.0; N_STATE];
    let mut acc = MeasureAccumulator::<f64>::new();
    let sys = Driveline(d);
    for n in 0..total {
        let t = n as f64 * dt;
        let y_n = y;
        // The last sample needs f(t, y) only; its step would not be used.
        let aux = if n + 1 < total {
            rk4_step(&sys, t, dt, &mut y, &mut k1)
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
            acc.add(t, &y_n, &k1, &aux, d.omega, d.half_backlash);
        }
        if !y.iter().chain(k1.iter()).all(|v| v.is_finite()) {
            return Outcome {
                status: Status::Diverged,
                measures: None,
                final_state: y,
            };
        }
    }
    Outcome {
        status: Status::Ok,
        measures: Some(acc.finish()),
        final_state: y,
    }
}
