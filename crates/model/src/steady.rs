//! The periodic steady state (docs/model.md §7b): the orbit every measure describes.
//!
//! Every excitation is a harmonic of the shaft rotation, so the forced response settles onto a
//! periodic orbit of period T_p = q·2π/Ω. The Poincaré map P integrates one period and removes
//! the rigid rotation; the steady state is its fixed point x* = P(x*).
//!
//! **How the engine gets there.** Plain settling (x ← P(x)) converges at the rate of the most
//! lightly damped mode, about 1,000 periods at shaft damping ratio 0.005. The engine instead
//! takes quasi-Newton steps on P(x) − x,
//!
//!   x ← x + (I − M̃)⁻¹·(P(x) − x),
//!
//! where M̃ = exp(Ā·T_p) is the monodromy matrix of the driveline linearised about its rigid
//! rotation (Ā the Jacobian of the right-hand side averaged over one period, by finite
//! differences of [`rhs`]), computed once per point. The real monodromy differs from M̃ only by
//! the periodic coefficients (Cardan joints, mesh-stiffness ripple) and the weak
//! nonlinearities, so each step removes most of what is left of the start-up transient,
//! whatever the damping: a few periods instead of a thousand. M̃ is only a preconditioner;
//! every answer is the fixed point of the true map P, checked on the true map.
//!
//! η + θ1 is conserved (η' = Ω − θ1'), so P − I is singular along the family of orbits that
//! differ by the phase between the motor and the shafts; the steps keep η + θ1 at its initial
//! value, which selects the orbit reached from the initial condition of §7.
//!
//! **When a point is settled.** Each period's window gives the measures m_n of the trajectory
//! from x_n. The relative change d_n = max over the measures (contact fractions aside) of
//! |m_n − m_(n−1)|/|m_n| bounds the error of m_(n−1); with the observed contraction
//! ρ = d_n/d_(n−1), the error of m_n is about ρ/(1 − ρ)·d_n. `steady_error` is
//! d_n·max(1, ρ/(1 − ρ)) — never below the asymptotic estimate, and d_n itself while the
//! contraction is faster than 1/2 — and infinite until three windows exist or while the
//! iteration does not contract. When a step fails to halve the residual (tooth separation, a
//! subharmonic: the linear model does not hold), the point goes on by plain settling from where
//! it is, which follows the physics; a point that never settles ends `not_settled` with the
//! measures of its last window, never an average.

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;

use crate::driveline::{idx, rhs, Derived, State, N_STATE};
use crate::error::ModelError;
use crate::measures::{Measures, Status};
use crate::params::{Params, Simulation};

/// How one point's answer was reached (the dataset columns beside the measures).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInfo {
    /// Periodic mode: estimated largest relative error of the measures (contact fractions
    /// aside) against the exact orbit \[-\], infinite while no estimate exists; `None` in
    /// the fixed mode.
    pub steady_error: Option<f64>,
    /// Periodic mode: periods integrated before the window; `None` in the fixed mode.
    pub settle_periods: Option<u32>,
    /// Periodic mode, a steady state (`ok`, or `implausible` after it): shaft periods T_p of
    /// the orbit the measures describe, n (1 for an ordinary point, n > 1 for a subharmonic of
    /// n periods); `None` where no orbit was reached (fixed mode, run-ups, non-periodic
    /// motion, divergence).
    pub period_multiple: Option<u32>,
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
            period_multiple: None,
            dt_used_s: dt_s,
            set_steps: steps,
        }
    }
}

/// Whole multiples of the shaft period tried for the common period, in order.
pub const PERIOD_MULTIPLES: [u32; 4] = [1, 2, 3, 4];

/// Indices of the measures that `steady_error` covers (all but the contact fractions).
pub const STEADY_MEASURES: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 11];

/// The period of a parameter set's orbit and the step that divides it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Period {
    /// q: shaft revolutions per period.
    pub revolutions: u32,
    /// T_p = q·60/speed_rpm \[s\].
    pub period_s: f64,
    /// RK4 steps per period, ceil(T_p/dt_s).
    pub steps: u64,
    /// The step used, T_p/steps \[s\] (≤ dt_s).
    pub dt_s: f64,
    /// Rigid rotation of θ1, θ3, θ5, θP over one period, Ω·T_p = 2π·q \[rad\].
    pub shaft_turn_rad: f64,
    /// Rigid rotation of θG, θL, θR over one period, Ω·(N1/N2)·T_p \[rad\].
    pub gear_turn_rad: f64,
}

impl Period {
    /// The period of `p` stepped at most `dt_s` \[s\] at a time (docs/model.md §7b), or an
    /// error naming the parameter that has none.
    pub fn of(p: &Params, dt_s: f64) -> Result<Self, ModelError> {
        if p.speed_rpm <= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "speed_rpm".into(),
                value: p.speed_rpm,
                allowed: "> 0 rpm in the periodic mode (a shaft at rest has no period; \
                          set periodic_steady_state: false for the fixed mode)"
                    .into(),
            });
        }
        let q = PERIOD_MULTIPLES
            .iter()
            .copied()
            .find(|&q| {
                let n = p.fluct_order * f64::from(q);
                (n - n.round()).abs() <= 1e-9 * n.max(1.0)
            })
            .ok_or_else(|| ModelError::InvalidParameter {
                name: "fluct_order".into(),
                value: p.fluct_order,
                allowed: "in the periodic mode, an order n_e with n_e·q a whole number for \
                          q = 1, 2, 3 or 4 (e.g. 2, 1.5, 4/3, 0.25), so that the response has \
                          a common period; set periodic_steady_state: false for the fixed mode"
                    .into(),
            })?;
        let period_s = f64::from(q) * 60.0 / p.speed_rpm;
        // ceil, forgiving the rounding of a period that is a whole number of dt_s
        let ratio = period_s / dt_s;
        let steps = ((ratio * (1.0 - 1e-12)).ceil() as u64).max(1);
        let shaft_turn_rad = std::f64::consts::TAU * f64::from(q);
        Ok(Self {
            revolutions: q,
            period_s,
            steps,
            dt_s: period_s / steps as f64,
            shaft_turn_rad,
            gear_turn_rad: shaft_turn_rad * p.pinion_teeth / p.gear_teeth,
        })
    }

    /// Removes one period's rigid rotation from the state at the period's end.
    #[inline]
    pub fn unwind(&self, y: &mut State<f64>) {
        use idx::*;
        for i in [THETA1, THETA3, THETA5, THETA_P] {
            y[i] -= self.shaft_turn_rad;
        }
        for i in [THETA_G, THETA_L, THETA_R] {
            y[i] -= self.gear_turn_rad;
        }
    }
}

/// Finite-difference perturbation of each state value, in its own unit: angles \[rad\],
/// translations \[m\], rates, η \[rad\].
fn perturbation(i: usize) -> f64 {
    match i {
        0..=6 => 1e-7,
        7..=14 => 1e-10,
        15..=21 => 1e-5,
        22..=29 => 1e-7,
        _ => 1e-7,
    }
}

/// Phase samples per period for the averaged Jacobian.
const JACOBIAN_SAMPLES: usize = 32;

/// Ā: the Jacobian ∂f/∂y of [`rhs`], averaged over one period along the rigid rotation from `y0`
/// (the initial condition), by forward differences.
pub fn averaged_jacobian(d: &Derived<f64>, period: &Period, y0: &State<f64>) -> Mat<f64> {
    use idx::*;
    let mut a = Mat::<f64>::zeros(N_STATE, N_STATE);
    let mut f0 = [0.0; N_STATE];
    let mut f1 = [0.0; N_STATE];
    let gear_speed = d.omega * d.lambda_p / d.lambda_g;
    let weight = 1.0 / JACOBIAN_SAMPLES as f64;
    for j in 0..JACOBIAN_SAMPLES {
        let t = period.period_s * j as f64 * weight;
        let mut y = *y0;
        for i in [THETA1, THETA3, THETA5, THETA_P] {
            y[i] += d.omega * t;
        }
        for i in [THETA_G, THETA_L, THETA_R] {
            y[i] += gear_speed * t;
        }
        rhs(d, t, &y, &mut f0);
        for col in 0..N_STATE {
            let h = perturbation(col);
            let mut yp = y;
            yp[col] += h;
            rhs(d, t, &yp, &mut f1);
            for row in 0..N_STATE {
                a[(row, col)] += (f1[row] - f0[row]) / h * weight;
            }
        }
    }
    a
}

/// exp(A) by scaling and squaring with a Taylor polynomial (Moler & Van Loan, method 3):
/// A/2^s has 1-norm below 1/8, where 18 terms leave an error far below rounding.
pub fn expm(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let norm = (0..n)
        .map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    if !norm.is_finite() {
        // no exponential to take (and the squaring count below would saturate): a NaN
        // preconditioner makes the point diverge, identically on every path
        return Mat::<f64>::from_fn(n, n, |_, _| f64::NAN);
    }
    // at most log2(f64::MAX/0.125) ≈ 1027 squarings
    let s = if norm > 0.125 {
        (norm / 0.125).log2().ceil() as i32
    } else {
        0
    };
    let scaled = a * faer::Scale(0.5f64.powi(s));
    let mut result = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for k in 1..=18 {
        term = &term * &scaled * faer::Scale(1.0 / k as f64);
        result += &term;
    }
    for _ in 0..s {
        result = &result * &result;
    }
    result
}

/// The preconditioner of the quasi-Newton steps: (I − M̃)⁻¹ with the row of η replaced by the
/// conservation of η + θ1.
#[derive(Debug, Clone)]
pub struct Preconditioner {
    inv: Box<[[f64; N_STATE]; N_STATE]>,
}

impl Preconditioner {
    /// Builds the preconditioner of one parameter set from its linearisation.
    pub fn new(d: &Derived<f64>, period: &Period, y0: &State<f64>) -> Self {
        let a = averaged_jacobian(d, period, y0);
        let m = expm(&(&a * faer::Scale(period.period_s)));
        let mut b = Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| {
            f64::from(u8::from(i == j)) - m[(i, j)]
        });
        for j in 0..N_STATE {
            b[(idx::ETA, j)] = 0.0;
        }
        b[(idx::ETA, idx::ETA)] = 1.0;
        b[(idx::ETA, idx::THETA1)] = 1.0;
        let inv = b.partial_piv_lu().inverse();
        let mut out = Box::new([[0.0; N_STATE]; N_STATE]);
        for (i, row) in out.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = inv[(i, j)];
            }
        }
        Self { inv: out }
    }

    /// The step s = (I − M̃)⁻¹·r' for the residual r = P(x) − x, r' being r with the
    /// conservation row set to 0 (η + θ1 unchanged).
    pub fn step(&self, r: &State<f64>) -> State<f64> {
        let mut r = *r;
        r[idx::ETA] = 0.0;
        std::array::from_fn(|i| {
            let row = &self.inv[i];
            let mut s = 0.0;
            for j in 0..N_STATE {
                s += row[j] * r[j];
            }
            s
        })
    }
}

/// How the steady state is sought, shared by every point of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyOptions {
    /// A point is settled when its `steady_error` is at most this \[-\].
    pub tol: f64,
    /// Periods allowed before the window.
    pub max_settle_periods: u32,
    /// Whole periods in the measurement window.
    pub window_periods: u32,
}

impl SteadyOptions {
    /// The options of a simulation setting.
    pub fn of(sim: &Simulation) -> Self {
        Self {
            tol: sim.steady_tol,
            max_settle_periods: sim.max_settle_periods as u32,
            window_periods: sim.window_periods as u32,
        }
    }
}

/// What the solver wants next after a period (a return value, never stored: the size of the
/// state it carries costs nothing).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Next {
    /// Integrate one more period from this state (t = 0), measuring it.
    Period(State<f64>),
    /// The search is over; the window is the period just measured, continued plainly for
    /// `window_periods − 1` more periods into the same measures.
    Finish,
}

/// The search for one point's orbit: fed the end state and measures of each period, it
/// answers where to start the next one.
#[derive(Debug, Clone)]
pub struct SteadySolver {
    pre: Preconditioner,
    options: SteadyOptions,
    /// Start of the period being integrated.
    x: State<f64>,
    /// Measures of the previous window.
    prev: Option<[f64; 12]>,
    /// Relative changes d of the last two windows.
    changes: [f64; 2],
    /// The residual norm before the previous quasi-Newton step.
    last_norm: Option<f64>,
    /// Plain settling only (after a step that did not contract).
    plain: bool,
    /// Periods integrated so far (window periods excluded).
    periods: u32,
    /// The estimate for the last window.
    error: f64,
    /// Settled (error ≤ tol).
    settled: bool,
}

/// The norm of a residual with each value scaled by a typical amplitude of its kind: angles
/// 1e-6 rad, translations 1e-9 m, angular rates 1e-3 rad/s, translation rates 1e-6 m/s.
fn weighted_norm(r: &State<f64>) -> f64 {
    r.iter()
        .enumerate()
        .map(|(i, v)| {
            let scale = match i {
                0..=6 | 30 => 1e-6,
                7..=14 => 1e-9,
                15..=21 => 1e-3,
                _ => 1e-6,
            };
            (v / scale) * (v / scale)
        })
        .sum::<f64>()
        .sqrt()
}

impl SteadySolver {
    /// A solver for the point `d`, starting at `y0` (the initial condition of §7).
    pub fn new(d: &Derived<f64>, period: &Period, y0: &State<f64>, options: SteadyOptions) -> Self {
        Self {
            pre: Preconditioner::new(d, period, y0),
            options,
            x: *y0,
            prev: None,
            changes: [f64::INFINITY; 2],
            last_norm: None,
            plain: false,
            periods: 0,
            error: f64::INFINITY,
            settled: false,
        }
    }

    /// Periods integrated before the window.
    pub fn settle_periods(&self) -> u32 {
        self.periods
    }

    /// `steady_error` of the last window.
    pub fn steady_error(&self) -> f64 {
        self.error
    }

    /// Whether the last window is settled.
    pub fn settled(&self) -> bool {
        self.settled
    }

    /// The status of a point that ended without diverging: `ok` when settled.
    pub fn status(&self) -> Status {
        if self.settled {
            Status::Ok
        } else {
            Status::NotSettled
        }
    }

    /// How the point's answer was reached, after `set_steps` RK4 steps of `period`'s step.
    pub fn info(&self, period: &Period, set_steps: u64) -> RunInfo {
        RunInfo {
            steady_error: Some(self.error),
            settle_periods: Some(self.periods),
            period_multiple: self.settled.then_some(1),
            dt_used_s: period.dt_s,
            set_steps,
        }
    }

    /// Takes the end state `y_end` (rigid rotation removed) and the measures of the period just
    /// integrated from the last state handed out.
    pub fn after_period(&mut self, y_end: &State<f64>, m: &Measures) -> Next {
        let m = m.to_array();
        self.periods += 1;
        let change = match self.prev {
            None => f64::INFINITY,
            Some(prev) => STEADY_MEASURES
                .iter()
                .map(|&i| relative_change(m[i], prev[i]))
                .fold(0.0, f64::max),
        };
        self.changes = [self.changes[1], change];
        self.prev = Some(m);
        self.error = estimate(self.changes);
        self.settled = self.error <= self.options.tol;
        let residual: State<f64> = std::array::from_fn(|i| y_end[i] - self.x[i]);
        let norm = weighted_norm(&residual);
        if self.settled || self.periods > self.options.max_settle_periods {
            // the window that was just measured started from x
            self.periods -= 1;
            return Next::Finish;
        }
        // A step must at least halve the residual; otherwise the linear model does not hold
        // (tooth separation, a subharmonic) and the point goes on by plain settling.
        if let Some(before) = self.last_norm {
            if norm.is_nan() || norm >= 0.5 * before {
                self.plain = true;
            }
        }
        self.x = if self.plain {
            *y_end
        } else {
            let s = self.pre.step(&residual);
            self.last_norm = Some(norm);
            std::array::from_fn(|i| self.x[i] + s[i])
        };
        Next::Period(self.x)
    }
}

/// |a − b| / |a|, 0 when both are 0.
fn relative_change(a: f64, b: f64) -> f64 {
    let diff = (a - b).abs();
    if diff == 0.0 {
        0.0
    } else {
        diff / a.abs()
    }
}

/// The error estimate of the latest window from the relative changes of the last two.
fn estimate([before, last]: [f64; 2]) -> f64 {
    if !last.is_finite() {
        return f64::INFINITY;
    }
    if !before.is_finite() || before == 0.0 {
        // one change only: no contraction known yet
        return if before == 0.0 { last } else { f64::INFINITY };
    }
    let rho = last / before;
    if rho <= 0.5 {
        last
    } else if rho < 1.0 {
        last * rho / (1.0 - rho)
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm_of_a_rotation_and_a_decay() {
        // exp([[-a, w], [-w, -a]]·t) = e^{-a t}·[[cos wt, sin wt], [−sin wt, cos wt]]
        let (a, w, t) = (3.0, 400.0, 0.04);
        let m = Mat::<f64>::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) | (1, 1) => -a * t,
            (0, 1) => w * t,
            _ => -w * t,
        });
        let e = expm(&m);
        let decay = (-a * t).exp();
        assert!((e[(0, 0)] - decay * (w * t).cos()).abs() < 1e-12);
        assert!((e[(0, 1)] - decay * (w * t).sin()).abs() < 1e-12);
        assert!((e[(1, 0)] + decay * (w * t).sin()).abs() < 1e-12);
    }

    #[test]
    fn period_of_orders() {
        let mut p = Params::default();
        let dt = Simulation::default().dt_s;
        let t = Period::of(&p, dt).unwrap();
        assert_eq!((t.revolutions, t.steps), (1, 4000));
        assert!((t.period_s - 0.04).abs() < 1e-15);
        p.fluct_order = 1.5;
        assert_eq!(Period::of(&p, dt).unwrap().revolutions, 2);
        p.fluct_order = 0.3;
        assert!(Period::of(&p, dt).is_err());
        p.fluct_order = 2.0;
        p.speed_rpm = 1234.5;
        let t = Period::of(&p, dt).unwrap();
        assert!(t.dt_s <= dt && t.dt_s * (t.steps as f64) - t.period_s < 1e-15);
        assert!(t.period_s / (t.steps - 1) as f64 > dt);
    }
}
