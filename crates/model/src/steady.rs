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
//! differences of [`rhs`](crate::rhs)), computed once per point. The real monodromy differs from M̃ only by
//! the periodic coefficients (Cardan joints, mesh-stiffness ripple) and the weak
//! nonlinearities, so each step removes most of what is left of the start-up transient,
//! whatever the damping: a few periods instead of a thousand. M̃ is only a preconditioner;
//! every answer is the fixed point of the true map P, checked on the true map.
//!
//! By default (the `harmonic_start` setting) the search starts at the periodic orbit of
//! harmonic balance with the same Ā as its operator ([`crate::precondition::harmonic`]), whose
//! first window is usually within steady_tol already, and at the initial condition of §7 where
//! the averaged model does not hold there; with the setting 0, at the initial condition.
//!
//! η + θ1 is conserved (η' = Ω − θ1'), so P − I is singular along the family of orbits that
//! differ by the phase between the motor and the shafts; the steps keep η + θ1 at its initial
//! value, which selects the orbit reached from the initial condition of §7.
//!
//! **Where the averaged model fails** (tooth separation, subharmonics) the point goes on by
//! plain settling, and from there by Newton steps with the true monodromy (finite-difference
//! columns over N_STATE probe periods), whose multipliers also decide the orbit's stability.
//! Plain settling finds period-n orbits (n ≤ [`MAX_PERIOD_MULTIPLE`]) and settles them in
//! windows of n periods, and labels quasi-periodic and chaotic motion from the 0-1 test and
//! the largest Lyapunov exponent (docs/model.md §7c).
//!
//! **When a point is settled.** `steady_error` bounds the relative error of the measures
//! (contact fractions aside) from the measures' changes between windows and, separately,
//! from the state: the distance to the orbit (twice the latest Newton step once two residuals
//! have halved, or after two windows once the residual fell 16-fold, or the residual envelope
//! over 1 − its contraction in plain settling) mapped to
//! the measures by their observed sensitivity; the larger counts (docs/model.md §7b). A point
//! that never settles ends with the measures of its last window, never an average.

use faer::Mat;

use crate::driveline::{idx, Derived, State, N_STATE};
use crate::floquet::probe_step;
pub use crate::floquet::{floquet_of, monodromy};
pub use crate::floquet::{Floquet, FloquetKind, UNSTABLE_MARGIN};
use crate::measures::{Measures, Status};
pub use crate::motion::Poincare;
pub use crate::motion::{weighted_norm, MAX_PERIOD_MULTIPLE, PERIOD_MATCH};
use crate::motion::{Sections, RESIDUAL_FLOOR};
use crate::params::Simulation;
pub use crate::period::{Period, PERIOD_MULTIPLES};
pub use crate::precondition::{averaged_jacobian, expm, Preconditioner};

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
    /// Periodic mode, with the `floquet` setting: the Floquet verdict of the orbit the
    /// measures describe (`ok` or `unstable`), from central differences at the orbit
    /// (docs/model.md §7d); `None` without the setting, for motion that does not repeat, and
    /// where the differences called an attractor of plain settling unstable.
    pub floquet: Option<Floquet>,
    /// Periodic mode: the Poincaré samples of the final motion; empty in the fixed mode.
    pub poincare: Poincare,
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
            floquet: None,
            poincare: Poincare::default(),
            dt_used_s: dt_s,
            set_steps: steps,
        }
    }
}

/// Indices of the measures that `steady_error` covers (all but the contact fractions).
pub const STEADY_MEASURES: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 11];

/// How the steady state is sought, shared by every point of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyOptions {
    /// A point is settled when its `steady_error` is at most this \[-\].
    pub tol: f64,
    /// Periods allowed before the window.
    pub max_settle_periods: u32,
    /// Whole periods in the measurement window.
    pub window_periods: u32,
    /// Take the Floquet multipliers of every period-1 orbit found (docs/model.md §7d).
    pub floquet: bool,
    /// Start the search at the harmonic-balance orbit of the averaged model
    /// (docs/model.md §7b, *The start*) instead of the initial condition of §7.
    pub harmonic_start: bool,
}

impl SteadyOptions {
    /// The options of a simulation setting.
    pub fn of(sim: &Simulation) -> Self {
        Self {
            tol: sim.steady_tol,
            max_settle_periods: sim.max_settle_periods as u32,
            window_periods: sim.window_periods as u32,
            floquet: sim.floquet != 0.0,
            harmonic_start: sim.harmonic_start != 0.0,
        }
    }
}

/// What the solver wants next after a period (a return value, never stored: the size of the
/// state it carries costs nothing).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Next {
    /// Integrate one more period from this state (t = 0), opening a fresh window.
    Period(State<f64>),
    /// Integrate one more period from the end state just handed in, adding it to the same
    /// window (a window of a subharmonic spans its n periods).
    Extend,
    /// The search is over; the window is the [`SteadySolver::window_len`] periods just
    /// measured, continued plainly for (`window_periods` − 1)·window_len more periods into the
    /// same measures.
    Finish,
}

/// Evaluations of the true monodromy matrix (N_STATE probe periods each) allowed per point.
const MAX_MONODROMIES: u32 = 3;

/// Plain periods after which a point that has not settled is first examined for
/// quasi-periodic or chaotic motion; later examinations follow every [`DECIDE_EVERY`].
pub const DECIDE_AFTER_PERIODS: u32 = 512;

/// Plain periods between examinations of a point that has not settled.
pub const DECIDE_EVERY: u32 = 256;

/// Successive examinations that must agree on a motion label before it is given (a chaotic
/// transient may still settle onto an orbit).
pub const DECIDE_VOTES: u32 = 2;

/// Pairs of periods of a Lyapunov estimate.
pub const LYAPUNOV_PAIRS: usize = 24;

/// Size ε of the shadow's offset in the weighted norm of [`weighted_norm`] (about 1e-9 rad) \[-\].
const LYAPUNOV_OFFSET: f64 = 1e-3;

/// A chaotic point's largest Lyapunov exponent exceeds this, per shaft period \[-\] (the chaotic
/// hard points of the tests: 0.6 to 1.8).
pub const CHAOS_LYAPUNOV: f64 = 0.1;

/// A quasi-periodic point's largest Lyapunov exponent is within ± this, per shaft period \[-\]
/// (a 24-pair estimate on an invariant circle scatters by a few 0.01 about 0).
pub const REGULAR_LYAPUNOV: f64 = 0.1;

/// Most Poincaré samples the 0-1 test of a decision uses (the latest ones).
pub const DECIDE_MAX_SAMPLES: usize = 512;

/// 0-1 test: K at or above this is chaotic (docs/model.md §7c) \[-\].
pub const CHAOS_K: f64 = 0.5;

/// 0-1 test: K at or below this is regular motion (periodic or quasi-periodic) \[-\].
pub const REGULAR_K: f64 = 0.3;

/// Where the search of one point is (a few per point: the probe's two states are kept inline).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Phase {
    /// Newton-type steps x ← x + H·(P(x) − x); `exact` once H comes from the true monodromy.
    Newton { exact: bool },
    /// Finite-difference columns of the true monodromy about `base`, whose end state is
    /// `base_end`: `col` is the column being integrated.
    Probe {
        base: State<f64>,
        /// The end of `base`'s own pass (forward differences; a verdict's central ones do not
        /// use it).
        base_end: State<f64>,
        col: usize,
        columns: Box<[[f64; N_STATE]; N_STATE]>,
        /// The monodromy is a stability verdict at an orbit already found, not the start of
        /// Newton steps.
        verdict: bool,
        /// Periods of each pass (the orbit's m: the monodromy is that of P^m), and those done
        /// of the current one.
        span: usize,
        count: usize,
        /// A verdict's column is in its second pass, from base − h·e_col (its first pass's
        /// end kept in `columns[col]`).
        minus: bool,
    },
    /// The orbit's window measured again after a verdict's probe periods, `count` of its
    /// periods done; the point then ends with this status.
    Remeasure { status: Status, count: usize },
    /// Plain settling x ← P^n(x) in windows of `n` periods, `count` periods into the current one.
    Plain { n: usize, count: usize },
    /// The largest Lyapunov exponent of plain settling, by pairs of periods from `base`: a
    /// shadow from base + ε·v (its end `shadow_end`), then the trajectory itself; `sum` of
    /// the logarithmic stretches over `pairs` pairs so far.
    Lyapunov {
        base: State<f64>,
        v: State<f64>,
        shadow_end: Option<State<f64>>,
        pairs: usize,
        sum: f64,
    },
}

/// The search for one point's orbit: fed the end state and measures of each period, it
/// answers where to start the next one (docs/model.md §7b, §7c).
#[derive(Debug, Clone)]
pub struct SteadySolver {
    pre: Preconditioner,
    options: SteadyOptions,
    phase: Phase,
    /// Start of the window being integrated.
    x: State<f64>,
    /// Measures of the previous window.
    prev: Option<[f64; 12]>,
    /// Relative measure changes d of the windows so far, latest last (up to [`HISTORY`]).
    changes: Vec<f64>,
    /// Weighted norms of the steps taken after each window, latest last (up to [`HISTORY`]).
    steps: Vec<f64>,
    /// Weighted norms of the residuals P(x) − x of each window, latest last (up to [`HISTORY`]).
    residuals: Vec<f64>,
    /// d_k/‖s_(k−1)‖ of the windows so far, latest last (up to [`HISTORY`]).
    sensitivity: Vec<f64>,
    /// The best point of the Newton-type search so far, and the step being tried from it.
    anchor: Option<Anchor>,
    /// Weighted residual norm at the base of the latest true monodromy.
    monodromy_base_norm: f64,
    /// Whether the latest true monodromy describes the orbit: its base was periodic to
    /// [`TRUSTED_BASE_NORM`], or its first whole step cut the residual a hundredfold
    /// (the linearisation held from the base to the orbit).
    monodromy_trusted: bool,
    /// The window being measured is the first whole step from a true monodromy's base.
    first_step: bool,
    /// True monodromies evaluated.
    monodromies: u32,
    /// The Floquet verdict of the latest true monodromy.
    floquet: Option<Floquet>,
    /// The verdict reported: of a monodromy taken at the orbit the point ends on.
    verdict: Option<Floquet>,
    /// The verdict being taken is at an orbit plain settling reached: an attractor, stable
    /// by that very fact.
    attractor: bool,
    /// Ω, the rigid shaft speed the Poincaré samples are measured from \[rad/s\].
    omega: f64,
    /// The search started at a harmonic-balance orbit: its estimate may be trusted from two
    /// windows (docs/model.md §7b).
    early_trust: bool,
    /// Where plain settling starts should an orbit found by Newton steps prove unstable.
    fallback: Option<State<f64>>,
    /// Plain settling's sections.
    sections: Sections,
    /// Plain periods integrated in this stretch of plain settling.
    plain_periods: u32,
    /// The latest largest-Lyapunov-exponent estimate, per period, and the plain period it
    /// was finished at.
    lyapunov: Option<(f64, u32)>,
    /// The label the latest examinations agreed on, and how many in a row.
    votes: Option<(Status, u32)>,
    /// Periods integrated so far (window periods excluded once finished).
    periods: u32,
    /// The estimate for the last window.
    error: f64,
    /// How the search ended.
    outcome: Option<Status>,
    /// Periods of the final window.
    window: usize,
    /// Shaft periods of the orbit reached (a divisor of `window`).
    orbit: usize,
}

/// The best point of a Newton-type search: its state, end state and residual norm, the step
/// from it and the fraction λ of that step being tried.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    x: State<f64>,
    end: State<f64>,
    norm: f64,
    step: State<f64>,
    lambda: f64,
}

/// Reduction of the plain residual after which Newton steps with the true monodromy are tried.
const NEAR_ORBIT_REDUCTION: f64 = 30.0;

/// Smallest fraction of a Newton step tried before the step is given up.
const MIN_LAMBDA: f64 = 1.0 / 16.0;

/// A true monodromy's stability verdict is trusted when its base was periodic to this
/// weighted residual norm (about 1e-5 rad, 1e-8 m) \[-\].
const TRUSTED_BASE_NORM: f64 = 10.0;

/// With two windows only, the Newton-type estimate is trusted once the second residual is at
/// most 1/this of the first (harmonic-balance starts cut it 100- to 1000-fold) \[-\].
const EARLY_CONTRACTION: f64 = 16.0;

/// Windows of history the estimates look back over.
const HISTORY: usize = 256;

fn push_capped(v: &mut Vec<f64>, x: f64) {
    if v.len() == HISTORY {
        v.remove(0);
    }
    v.push(x);
}

impl SteadySolver {
    /// A solver for the point `d` whose initial condition of §7 is `y0`: its preconditioner is
    /// built about `y0`, and with the `harmonic_start` setting its search starts at the
    /// harmonic-balance orbit of the averaged model ([`crate::precondition::harmonic`]), or at
    /// `y0` where that does not converge; without it, at `y0`.
    /// The first period is integrated from [`SteadySolver::window_start`].
    pub fn new(d: &Derived<f64>, period: &Period, y0: &State<f64>, options: SteadyOptions) -> Self {
        if !options.harmonic_start {
            return Self::with(Preconditioner::new(d, period, y0), *y0, options, d.omega);
        }
        let (pre, start) = Preconditioner::with_start(d, period, y0);
        let started = start.is_some();
        let mut solver = Self::with(pre, start.unwrap_or(*y0), options, d.omega);
        solver.early_trust = started;
        solver
    }

    /// A solver for the point `d` (preconditioner about its initial condition `y0`) whose
    /// search starts from `start`, a neighbour's continued orbit (docs/model.md §7e), with no
    /// harmonic-balance start.
    pub fn continued(
        d: &Derived<f64>,
        period: &Period,
        y0: &State<f64>,
        options: SteadyOptions,
        start: &State<f64>,
    ) -> Self {
        Self::with(Preconditioner::new(d, period, y0), *start, options, d.omega)
    }

    fn with(pre: Preconditioner, x: State<f64>, options: SteadyOptions, omega: f64) -> Self {
        Self {
            pre,
            options,
            phase: Phase::Newton { exact: false },
            x,
            prev: None,
            changes: Vec::new(),
            steps: Vec::new(),
            residuals: Vec::new(),
            sensitivity: Vec::new(),
            anchor: None,
            monodromy_base_norm: f64::INFINITY,
            monodromy_trusted: false,
            first_step: false,
            monodromies: 0,
            floquet: None,
            verdict: None,
            attractor: false,
            omega,
            early_trust: false,
            fallback: None,
            sections: Sections::default(),
            plain_periods: 0,
            lyapunov: None,
            votes: None,
            periods: 0,
            error: f64::INFINITY,
            outcome: None,
            window: 1,
            orbit: 1,
        }
    }

    /// The solver of [`SteadySolver::new`] (its preconditioner built about the initial
    /// condition `y0` of §7) whose search starts from `start` instead: a neighbour's continued
    /// orbit (docs/model.md §7e), whose teeth may be apart at t = 0 where the rigid rotation
    /// from `y0` keeps them in contact. [`SteadySolver::continued`] does the same without
    /// computing the harmonic-balance start first.
    pub fn starting_at(mut self, start: &State<f64>) -> Self {
        self.x = *start;
        self
    }

    /// Periods integrated before the window.
    pub fn settle_periods(&self) -> u32 {
        self.periods
    }

    /// `steady_error` of the last window.
    pub fn steady_error(&self) -> f64 {
        self.error
    }

    /// Whether the last window is a verified steady state.
    pub fn settled(&self) -> bool {
        self.outcome == Some(Status::Ok)
    }

    /// Shaft periods in the window the search ended on (n of a period-n orbit).
    pub fn window_len(&self) -> usize {
        self.window
    }

    /// The start of the window being integrated (after [`Next::Finish`]: of the final window).
    pub fn window_start(&self) -> State<f64> {
        self.x
    }

    /// The status of a point that ended without diverging.
    pub fn status(&self) -> Status {
        self.outcome.unwrap_or(Status::NotSettled)
    }

    /// How the point's answer was reached, after `set_steps` RK4 steps of `period`'s step.
    pub fn info(&self, period: &Period, set_steps: u64) -> RunInfo {
        RunInfo {
            steady_error: Some(self.error),
            settle_periods: Some(self.periods),
            period_multiple: matches!(self.outcome, Some(Status::Ok | Status::Unstable))
                .then_some(self.orbit.min(self.window) as u32),
            floquet: self.verdict,
            poincare: self.poincare(),
            dt_used_s: period.dt_s,
            set_steps,
        }
    }

    /// The Poincaré samples of the motion the search ended on: the orbit's start for an orbit
    /// of Newton steps, the last n sections of a period-n orbit of plain settling, the latest
    /// sections of motion that does not repeat.
    fn poincare(&self) -> Poincare {
        let dev = |v: f64| v - self.omega;
        let speed = idx::THETA_P + crate::driveline::N_DOF;
        let obs = &self.sections.observable;
        // a period-n orbit (n > 1) comes from plain settling, whose sections end on it
        let plain_end =
            self.window > 1 || matches!(self.phase, Phase::Plain { .. } | Phase::Lyapunov { .. });
        if self.outcome.is_none() {
            return Poincare::default();
        }
        if !plain_end || obs.is_empty() {
            return Poincare::of(&[dev(self.x[speed])]);
        }
        let n = if self.outcome == Some(Status::Ok) {
            self.orbit.min(self.window)
        } else {
            obs.len()
        };
        let tail: Vec<f64> = obs[obs.len().saturating_sub(n)..]
            .iter()
            .map(|&v| dev(v))
            .collect();
        Poincare::of(&tail)
    }

    /// Ends the search with `status` on the window just measured.
    fn finish(&mut self, status: Status) -> Next {
        self.outcome = Some(status);
        self.periods -= self.window as u32;
        Next::Finish
    }

    /// Takes the end state `y_end` (rigid rotation removed) and the measures of the period just
    /// integrated from the last state handed out (for [`Next::Extend`], of the window so far).
    pub fn after_period(&mut self, y_end: &State<f64>, m: &Measures) -> Next {
        self.periods += 1;
        // each phase's handler puts back the phase it goes on in
        match std::mem::replace(&mut self.phase, Phase::Newton { exact: false }) {
            Phase::Probe {
                base,
                base_end,
                col,
                columns,
                verdict,
                span,
                count,
                minus,
            } => {
                if count + 1 < span {
                    // the pass goes on: P^m is m periods
                    self.phase = Phase::Probe {
                        base,
                        base_end,
                        col,
                        columns,
                        verdict,
                        span,
                        count: count + 1,
                        minus,
                    };
                    return Next::Extend;
                }
                self.after_probe(base, base_end, col, columns, verdict, span, minus, y_end)
            }
            Phase::Remeasure { status, count } => {
                if count + 1 < self.window {
                    self.phase = Phase::Remeasure {
                        status,
                        count: count + 1,
                    };
                    return Next::Extend;
                }
                self.phase = Phase::Remeasure { status, count };
                self.finish(status)
            }
            Phase::Newton { exact } => self.after_newton(exact, y_end, m),
            Phase::Lyapunov {
                base,
                v,
                shadow_end,
                pairs,
                sum,
            } => self.after_lyapunov(base, v, shadow_end, pairs, sum, y_end),
            Phase::Plain { n, count } => self.after_plain(n, count, y_end, m),
        }
    }

    /// A probe period of the true monodromy about `base` has ended in `y_end`: the next
    /// column, or, with all columns, the monodromy and the first Newton step.
    fn after_probe(
        &mut self,
        base: State<f64>,
        base_end: State<f64>,
        mut col: usize,
        mut columns: Box<[[f64; N_STATE]; N_STATE]>,
        verdict: bool,
        span: usize,
        minus: bool,
        y_end: &State<f64>,
    ) -> Next {
        let h = probe_step(col);
        if verdict && !minus {
            // a verdict's central difference: the pass from base − h·e_col next
            columns[col] = *y_end;
            let mut next = base;
            next[col] -= h;
            self.phase = Phase::Probe {
                base,
                base_end,
                col,
                columns,
                verdict,
                span,
                count: 0,
                minus: true,
            };
            return Next::Period(next);
        }
        for i in 0..N_STATE {
            columns[col][i] = if verdict {
                (columns[col][i] - y_end[i]) / (2.0 * h)
            } else {
                (y_end[i] - base_end[i]) / h
            };
        }
        col += 1;
        if col < N_STATE {
            let mut next = base;
            next[col] += probe_step(col);
            self.phase = Phase::Probe {
                base,
                base_end,
                col,
                columns,
                verdict,
                span,
                count: 0,
                minus: false,
            };
            return Next::Period(next);
        }
        let m = Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| columns[j][i]);
        self.floquet = floquet_of(&m);
        if verdict {
            // the orbit's own multipliers: its window is measured again, then the point ends
            self.verdict = self.floquet;
            if self.attractor && self.floquet.is_some_and(|f| f.unstable()) {
                // plain settling converged onto this orbit, so it is stable: differences that
                // say otherwise are not the map's derivative (a switching force, grazing
                // contact), and no multipliers are reported
                self.verdict = None;
            }
            let status = match self.verdict {
                Some(f) if f.unstable() => Status::Unstable,
                _ => Status::Ok,
            };
            self.phase = Phase::Remeasure { status, count: 0 };
            self.x = base;
            return Next::Period(base);
        }
        self.pre = Preconditioner::of_monodromy(&m);
        self.monodromies += 1;
        self.phase = Phase::Newton { exact: true };
        let residual: State<f64> = std::array::from_fn(|i| base_end[i] - base[i]);
        let norm = weighted_norm(&residual);
        self.monodromy_base_norm = norm;
        self.monodromy_trusted = norm <= TRUSTED_BASE_NORM;
        self.first_step = true;
        let s = self.pre.step(&residual);
        self.anchor = Some(Anchor {
            x: base,
            end: base_end,
            norm,
            step: s,
            lambda: 1.0,
        });
        // the step from the base replaces the one the last window had taken
        self.steps.pop();
        push_capped(&mut self.steps, weighted_norm(&s));
        self.residuals.pop();
        push_capped(&mut self.residuals, norm);
        self.x = std::array::from_fn(|i| base[i] + s[i]);
        Next::Period(self.x)
    }

    /// A window of a Newton-type search (averaged preconditioner, or the true monodromy when
    /// `exact`) has ended in `y_end` with measures `m`.
    fn after_newton(&mut self, exact: bool, y_end: &State<f64>, m: &Measures) -> Next {
        self.phase = Phase::Newton { exact };
        let residual: State<f64> = std::array::from_fn(|i| y_end[i] - self.x[i]);
        let norm = weighted_norm(&residual);
        let s = self.pre.step(&residual);
        self.record_window(m, norm, weighted_norm(&s));
        self.error = self.newton_estimate();
        if self.error <= self.options.tol {
            return self.accept_newton(exact, y_end);
        }
        if self.periods > self.options.max_settle_periods {
            return self.finish(Status::NotSettled);
        }
        // A step is kept when it shrinks the residual enough: to half for a whole step,
        // by λ/2 for a fraction λ of one. Otherwise the linear model does not hold
        // (tooth separation, a subharmonic): a step of the true monodromy is shortened;
        // a step of the averaged one (or a step shortened to MIN_LAMBDA) gives way to the
        // true monodromy about the best point, and once that too has failed, to plain
        // settling.
        if std::mem::take(&mut self.first_step) && norm <= 0.01 * self.monodromy_base_norm {
            self.monodromy_trusted = true;
        }
        let kept = match &self.anchor {
            None => true,
            Some(a) => {
                norm <= RESIDUAL_FLOOR
                    || (norm.is_finite() && norm <= (1.0 - 0.5 * a.lambda) * a.norm)
            }
        };
        if kept {
            self.anchor = Some(Anchor {
                x: self.x,
                end: *y_end,
                norm,
                step: s,
                lambda: 1.0,
            });
            self.x = std::array::from_fn(|i| self.x[i] + s[i]);
            return Next::Period(self.x);
        }
        let mut a = self.anchor.expect("a step was taken from an anchor");
        if self.fallback.is_none() {
            self.fallback = Some(if norm.is_finite() && norm < a.norm {
                *y_end
            } else {
                a.end
            });
        }
        if exact && a.lambda > MIN_LAMBDA {
            a.lambda *= 0.25;
            self.x = std::array::from_fn(|i| a.x[i] + a.lambda * a.step[i]);
            self.anchor = Some(a);
            return Next::Period(self.x);
        }
        // on from the better of the anchor and the point just measured
        let best = if norm.is_finite() && norm < a.norm {
            *y_end
        } else {
            a.end
        };
        // a stretch of plain settling interrupted by these steps goes on
        let resume = self.plain_periods > 0;
        self.start_plain(best, !resume)
    }

    /// A period of a Lyapunov estimate has ended in `y_end`: the shadow's (then the
    /// trajectory's own follows) or the trajectory's (one more pair, or the decision).
    fn after_lyapunov(
        &mut self,
        base: State<f64>,
        v: State<f64>,
        shadow_end: Option<State<f64>>,
        mut pairs: usize,
        mut sum: f64,
        y_end: &State<f64>,
    ) -> Next {
        let Some(shadow) = shadow_end else {
            // the shadow's period has ended: now the trajectory's own
            self.phase = Phase::Lyapunov {
                base,
                v,
                shadow_end: Some(*y_end),
                pairs,
                sum,
            };
            return Next::Period(base);
        };
        let diff: State<f64> = std::array::from_fn(|i| shadow[i] - y_end[i]);
        let stretch = weighted_norm(&diff) / LYAPUNOV_OFFSET;
        sum += stretch.max(f64::MIN_POSITIVE).ln();
        pairs += 1;
        let v = unit(&diff);
        let window_start = base;
        let base = *y_end;
        self.plain_periods += 1;
        self.sections.push(y_end);
        if self.periods > self.options.max_settle_periods {
            self.x = window_start;
            self.window = 1;
            // ended in plain settling: the Poincaré samples are its sections
            self.phase = Phase::Plain { n: 1, count: 0 };
            return self.finish(Status::NotSettled);
        }
        if pairs < LYAPUNOV_PAIRS && stretch.is_finite() {
            let start: State<f64> = std::array::from_fn(|i| base[i] + LYAPUNOV_OFFSET * v[i]);
            self.phase = Phase::Lyapunov {
                base,
                v,
                shadow_end: None,
                pairs,
                sum,
            };
            return Next::Period(start);
        }
        let exponent = sum / pairs as f64;
        self.lyapunov = Some((exponent, self.plain_periods));
        let judged = match self.judge() {
            Judgement::Label(status) => Some(status),
            _ => None,
        };
        let votes = match (judged, self.votes) {
            (Some(now), Some((before, n))) if now == before => n + 1,
            (Some(_), _) => 1,
            (None, _) => 0,
        };
        self.votes = judged.map(|status| (status, votes));
        if let Some(status) = judged.filter(|_| votes >= DECIDE_VOTES) {
            // the window: the trajectory's period just measured
            self.x = window_start;
            self.window = 1;
            self.phase = Phase::Plain { n: 1, count: 0 };
            return self.finish(status);
        }
        self.start_plain(base, false)
    }

    /// A period of plain settling in windows of `n` periods (`count` of the window done before
    /// it) has ended in `y_end`, with the window's measures `m` so far.
    fn after_plain(&mut self, n: usize, count: usize, y_end: &State<f64>, m: &Measures) -> Next {
        let count = count + 1;
        self.plain_periods += 1;
        self.sections.push(y_end);
        if count < n {
            self.phase = Phase::Plain { n, count };
            return Next::Extend;
        }
        let n_now = n;
        self.phase = Phase::Plain { n, count: 0 };
        let residual: State<f64> = std::array::from_fn(|i| y_end[i] - self.x[i]);
        let norm = weighted_norm(&residual);
        self.record_window(m, norm, norm);
        self.error = self.plain_estimate();
        if self.error <= self.options.tol {
            if n_now > 1 {
                // the orbit's own period: the smallest divisor of n that repeats
                // (a window of n periods covers n/m whole orbits: the same measures)
                self.orbit = self.sections.exact_period(n_now);
            }
            if self.options.floquet {
                return self.plain_verdict();
            }
            return self.finish(Status::Ok);
        }
        if self.periods > self.options.max_settle_periods {
            return self.finish(Status::NotSettled);
        }
        if n_now == 1 && self.decision_due() {
            match self.judge() {
                // labels are given after a Lyapunov estimate only
                Judgement::Label(_) => {}
                Judgement::NeedLyapunov => {
                    let v = unit(&residual);
                    return self.start_lyapunov(*y_end, v);
                }
                Judgement::Undecided => {}
            }
        }
        if n_now == 1 && self.monodromies < MAX_MONODROMIES && self.newton_due() {
            // close enough to the orbit for its linearisation: Newton steps
            return self.probe(self.x, *y_end, false);
        }
        if n_now == 1 {
            if let Some(n) = self.sections.period_multiple() {
                // windows of n periods from here: a fresh history
                self.phase = Phase::Plain { n, count: 0 };
                self.window = n;
                self.orbit = n;
                self.prev = None;
                self.changes.clear();
                self.steps.clear();
                self.residuals.clear();
                self.sensitivity.clear();
            }
        }
        self.x = *y_end;
        Next::Period(self.x)
    }

    /// A Newton-type search reached its estimate at the window from `self.x` that ended in
    /// `y_end`.
    ///
    /// An orbit of the averaged preconditioner's smooth search is kept, after a stability
    /// verdict at the orbit with the `floquet` setting (docs/model.md §7d). One found with
    /// the true monodromy is kept when that monodromy, taken close to the orbit, shows it
    /// stable; with the `floquet` setting, stable or unstable, the orbit then gets the
    /// central-difference verdict at the orbit itself, which decides between `ok` and
    /// `unstable`. Otherwise the monodromy is taken again about the orbit; an unstable orbit
    /// without the setting, like an undecidable one or once no evaluation is left, gives way
    /// to plain settling (which reaches only stable motion).
    fn accept_newton(&mut self, exact: bool, y_end: &State<f64>) -> Next {
        if !exact {
            if self.options.floquet {
                return self.probe(self.x, *y_end, true);
            }
            return self.finish(Status::Ok);
        }
        let trusted = self.monodromy_trusted;
        match self.floquet {
            Some(f) if trusted && (f.stable() || (f.unstable() && self.options.floquet)) => {
                if self.options.floquet {
                    // the verdict reported is the central-difference one, at the orbit
                    return self.probe(self.x, *y_end, true);
                }
                return self.finish(Status::Ok);
            }
            Some(f) if trusted && !f.unstable() => {}
            _ if !trusted && self.monodromies < MAX_MONODROMIES => {
                return self.probe(self.x, *y_end, false);
            }
            _ => {}
        }
        // An unstable (or undecidable) orbit: plain settling from before the Newton steps,
        // which will not be tried again.
        let start = self.fallback.unwrap_or(*y_end);
        self.monodromies = MAX_MONODROMIES;
        self.error = f64::INFINITY;
        self.start_plain(start, true)
    }

    /// Whether plain settling has come close enough to a period-1 orbit for Newton steps with
    /// its true monodromy: the residual's envelope over the last 4 windows is below
    /// 1/[`NEAR_ORBIT_REDUCTION`] of that over the first 4 of this stretch of plain settling.
    fn near_orbit(&self) -> bool {
        let k = self.steps.len();
        if !(8..HISTORY).contains(&k) {
            return false;
        }
        let first = self.steps[..4].iter().copied().fold(0.0, f64::max);
        let last = self.steps[k - 4..].iter().copied().fold(0.0, f64::max);
        last * NEAR_ORBIT_REDUCTION <= first
    }

    /// Starts the finite-difference columns of the true monodromy about `base`, whose end
    /// state is `base_end`.
    fn probe(&mut self, base: State<f64>, base_end: State<f64>, verdict: bool) -> Next {
        let mut next = base;
        next[0] += probe_step(0);
        self.phase = Phase::Probe {
            base,
            base_end,
            col: 0,
            columns: Box::new([[0.0; N_STATE]; N_STATE]),
            verdict,
            span: 1,
            count: 0,
            minus: false,
        };
        Next::Period(next)
    }

    /// Starts the stability verdict at the orbit of plain settling that starts at `self.x`
    /// and repeats after `self.orbit` periods: the monodromy of P^m (docs/model.md §7d).
    fn plain_verdict(&mut self) -> Next {
        self.attractor = true;
        let mut next = self.x;
        next[0] += probe_step(0);
        self.phase = Phase::Probe {
            base: self.x,
            base_end: self.x,
            col: 0,
            columns: Box::new([[0.0; N_STATE]; N_STATE]),
            verdict: true,
            span: self.orbit.min(self.window),
            count: 0,
            minus: false,
        };
        Next::Period(next)
    }

    /// Switches to plain settling from `start`, with a fresh history.
    /// `fresh`: a new stretch of plain settling (its sections and decisions start over);
    /// otherwise the stretch interrupted by Newton steps goes on from `start`.
    fn start_plain(&mut self, start: State<f64>, fresh: bool) -> Next {
        self.phase = Phase::Plain { n: 1, count: 0 };
        if fresh {
            self.sections = Sections::default();
            self.plain_periods = 0;
            self.lyapunov = None;
        }
        self.window = 1;
        self.orbit = 1;
        self.prev = None;
        self.changes.clear();
        self.steps.clear();
        self.residuals.clear();
        self.sensitivity.clear();
        self.x = start;
        Next::Period(start)
    }

    /// Records a window's measures `m`, the norm of its residual and of the step taken after it.
    fn record_window(&mut self, m: &Measures, residual: f64, step: f64) {
        let m = m.to_array();
        let change = match self.prev {
            None => f64::INFINITY,
            Some(prev) => STEADY_MEASURES
                .iter()
                .map(|&i| relative_change(m[i], prev[i]))
                .fold(0.0, f64::max),
        };
        self.prev = Some(m);
        if let (Some(&before), true) = (self.steps.last(), change.is_finite()) {
            push_capped(
                &mut self.sensitivity,
                if before > 0.0 { change / before } else { 0.0 },
            );
        }
        push_capped(&mut self.changes, change);
        push_capped(&mut self.steps, step);
        push_capped(&mut self.residuals, residual);
    }

    /// The estimate of a Newton-type search (docs/model.md §7b): trusted once the last two
    /// residuals each shrank by half (or lie at rounding level), or, with only two windows, once
    /// the second residual is at most 1/[`EARLY_CONTRACTION`] of the first, so that the
    /// distance to the orbit is at most twice the latest step and the measures' errors shrink
    /// from window to window (by half; with two windows, by a third, and the one change counts
    /// twice); then the larger of the measures' own estimate and that distance mapped to the
    /// measures by their observed sensitivity.
    fn newton_estimate(&self) -> f64 {
        let k = self.residuals.len();
        if k < 2 {
            return f64::INFINITY;
        }
        let shrank = |a: f64, b: f64| b <= 0.5 * a || b <= RESIDUAL_FLOOR;
        let r = &self.residuals[k.saturating_sub(3)..];
        if k == 2 && !self.early_trust {
            return f64::INFINITY;
        }
        let trusted = if k == 2 {
            r[1] * EARLY_CONTRACTION <= r[0] || r[1] <= RESIDUAL_FLOOR
        } else {
            shrank(r[0], r[1]) && shrank(r[1], r[2])
        };
        if !trusted {
            return f64::INFINITY;
        }
        let (s1, s2) = (self.steps[k - 2], self.steps[k - 1]);
        let c = self.changes.len();
        let (before, last) = (self.changes[c - 2], self.changes[c - 1]);
        let mut by_measures = if k == 2 {
            // one change only: the later window's error e2 against the earlier one's e1 is
            // assumed to be at most 2/3 of it, so that d ≥ e1 − e2 ≥ e2/2
            2.0 * last
        } else {
            estimate([before, last])
        };
        if by_measures.is_infinite() && s1 <= RESIDUAL_FLOOR && s2 <= RESIDUAL_FLOOR {
            // at rounding level the changes no longer contract: each bounds the error
            by_measures = before.max(last);
        }
        let tail = &self.sensitivity[self.sensitivity.len().saturating_sub(2)..];
        let sensitivity = tail.iter().copied().fold(0.0, f64::max);
        by_measures.max(2.0 * sensitivity * s2)
    }

    /// The estimate of plain settling (docs/model.md §7b): the contraction ρ of the residual's
    /// envelope over the last 2K windows, K = max(8, windows/4), bounds the distance to the
    /// orbit by envelope/(1 − ρ), mapped to the measures by their largest observed
    /// sensitivity; infinite while fewer than 2K windows exist or the envelope does not shrink.
    fn plain_estimate(&self) -> f64 {
        let k = self.steps.len();
        let window = 8.max(k / 4);
        if k < 2 * window {
            return f64::INFINITY;
        }
        let envelope = |a: usize, b: usize| self.steps[a..b].iter().copied().fold(0.0, f64::max);
        let now = envelope(k - window, k);
        let before = envelope(k - 2 * window, k - window);
        if now.is_nan() || now >= before {
            return f64::INFINITY;
        }
        let rho = (now / before).powf(1.0 / window as f64);
        let tail = &self.sensitivity[self.sensitivity.len().saturating_sub(window)..];
        let sensitivity = tail.iter().copied().fold(0.0, f64::max);
        let last = *self.changes.last().unwrap_or(&f64::INFINITY);
        last.max(sensitivity * now / (1.0 - rho))
    }

    /// Whether a plain period-1 stretch is at one of its decision points: after
    /// [`DECIDE_AFTER_PERIODS`] plain periods, then every [`DECIDE_EVERY`].
    fn decision_due(&self) -> bool {
        let p = self.plain_periods;
        p >= DECIDE_AFTER_PERIODS && (p - DECIDE_AFTER_PERIODS).is_multiple_of(DECIDE_EVERY)
    }

    /// Whether Newton steps with the true monodromy are worth a try from plain settling:
    /// once the residual has fallen [`NEAR_ORBIT_REDUCTION`]-fold, or at plain periods 96,
    /// 224, … once it has fallen fourfold below the stretch's largest.
    fn newton_due(&self) -> bool {
        if self.near_orbit() {
            return true;
        }
        let p = self.plain_periods;
        if self.lyapunov.is_some() {
            // examined already: the motion is not near an orbit
            return false;
        }
        let k = self.steps.len();
        if p < 96 || !(p - 96).is_multiple_of(128) || k < 8 {
            return false;
        }
        let largest = self.steps.iter().copied().fold(0.0, f64::max);
        let last = self.steps[k - 8..].iter().copied().fold(0.0, f64::max);
        4.0 * last <= largest
    }

    /// The motion of a period-1 stretch of plain settling that has not settled
    /// (docs/model.md §7c), from the 0-1 test's K on its latest sections (at most
    /// [`DECIDE_MAX_SAMPLES`]) and its largest Lyapunov exponent λ per period:
    /// `Chaotic` when K ≥ [`CHAOS_K`] and λ > [`CHAOS_LYAPUNOV`]; `QuasiPeriodic` when
    /// K ≤ [`REGULAR_K`], |λ| ≤ [`REGULAR_LYAPUNOV`], no period-n orbit repeats and the
    /// residual has not shrunk over the stretch; a λ is asked for when K points either way and
    /// none was estimated since the last decision point.
    fn judge(&self) -> Judgement {
        let obs = &self.sections.observable;
        let samples = &obs[obs.len().saturating_sub(DECIDE_MAX_SAMPLES)..];
        let Some(k) = crate::motion::zero_one_k(samples) else {
            return Judgement::Undecided;
        };
        let chaotic = k >= CHAOS_K;
        let regular = k <= REGULAR_K;
        if !chaotic && !regular {
            return Judgement::Undecided;
        }
        let fresh = self
            .lyapunov
            .filter(|&(_, at)| self.plain_periods - at <= LYAPUNOV_PAIRS as u32);
        let Some((lambda, _)) = fresh else {
            return Judgement::NeedLyapunov;
        };
        if chaotic && lambda > CHAOS_LYAPUNOV {
            return Judgement::Label(Status::Chaotic);
        }
        if regular && lambda.abs() <= REGULAR_LYAPUNOV && self.sections.period_multiple().is_none()
        {
            // an invariant circle: the residual keeps its size over the whole stretch
            let n = self.steps.len();
            let half = n / 2;
            let envelope =
                |a: usize, b: usize| self.steps[a..b].iter().copied().fold(0.0, f64::max);
            if n >= 64 && envelope(half, n) >= 0.9 * envelope(0, half) {
                return Judgement::Label(Status::QuasiPeriodic);
            }
        }
        Judgement::Undecided
    }

    /// Starts a Lyapunov estimate from `base`, the shadow offset along `v` (a unit vector of
    /// [`weighted_norm`]).
    fn start_lyapunov(&mut self, base: State<f64>, v: State<f64>) -> Next {
        self.phase = Phase::Lyapunov {
            base,
            v,
            shadow_end: None,
            pairs: 0,
            sum: 0.0,
        };
        Next::Period(std::array::from_fn(|i| base[i] + LYAPUNOV_OFFSET * v[i]))
    }
}

/// What a decision point makes of a stretch of plain settling.
enum Judgement {
    /// A motion label.
    Label(Status),
    /// A Lyapunov estimate is needed first.
    NeedLyapunov,
    /// Not decidable yet.
    Undecided,
}

/// `r` scaled to 1 in [`weighted_norm`] (a fixed direction when `r` is 0 or not finite).
fn unit(r: &State<f64>) -> State<f64> {
    let norm = weighted_norm(r);
    if norm.is_finite() && norm > 0.0 {
        std::array::from_fn(|i| r[i] / norm)
    } else {
        let mut v = [0.0; N_STATE];
        v[idx::THETA_P] = 1e-6;
        v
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
}
