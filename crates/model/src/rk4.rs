//! Classical fixed-step RK4 (Kutta 1901; e.g. Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! Table 1.2), written over [`Real`], and the one divergence test of every run.
//!
//! The integrator knows nothing of Cardan joints: it steps any right-hand side `f(t, y, dy)`
//! of a fixed-size state ([`OdeSystem`]). [`Driveline`] and [`Ramped`] are the driveline's
//! [`rhs`] as such a system; the scalar run ([`crate::integrate`]) and the batch
//! ([`crate::batch`]) both step them with [`rk4_step`].

use crate::driveline::{rhs, Aux, Derived, State, N_STATE};
use crate::params::MAX_ANGLE_RAD;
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

/// The driveline during a run-up (docs/model.md §4b): [`rhs`] with the governor's reference
/// speed Ω(t) rising linearly from Ω0 after `start_s` for `ramp_duration_s` at `ramp_accel`,
/// then held, and the motor ripple at the phase n_e·θ_ref(t) + φ_f of the reference angle
/// θ_ref = ∫Ω dt. Scalar only: the batch path has no run-ups.
#[derive(Debug, Clone, Copy)]
pub struct Ramped<'a> {
    /// The driveline (its `ramp_accel` > 0, its Ω0 the run-up's start speed).
    pub d: &'a Derived<f64>,
    /// Time the ramp starts \[s\]: the fixed mode's settling time `settle_s`, held at Ω0.
    pub start_s: f64,
}

impl Ramped<'_> {
    /// Time into the ramp, clamped to it, and time past its end \[s\].
    fn phases(&self, t: f64) -> (f64, f64) {
        let d = self.d;
        let into = (t - self.start_s).clamp(0.0, d.ramp_duration_s);
        let past = (t - self.start_s - d.ramp_duration_s).max(0.0);
        (into, past)
    }

    /// The reference speed Ω(t) [rad/s].
    pub fn omega(&self, t: f64) -> f64 {
        self.d.omega + self.d.ramp_accel * self.phases(t).0
    }

    /// The reference angle θ_ref(t) = ∫₀ᵗ Ω dt \[rad\].
    pub fn angle(&self, t: f64) -> f64 {
        let d = self.d;
        let (into, past) = self.phases(t);
        d.omega * t + 0.5 * d.ramp_accel * into * into + d.ramp_accel * d.ramp_duration_s * past
    }
}

impl OdeSystem<f64, N_STATE> for Ramped<'_> {
    type Aux = Aux<f64>;
    #[inline(always)]
    fn eval(&self, t: f64, y: &State<f64>, dy: &mut State<f64>) -> Aux<f64> {
        let mut d = *self.d;
        d.omega = self.omega(t);
        // fluct_omega·t + fluct_phase = n_e·θ_ref(t) + φ_f
        d.fluct_phase =
            self.d.fluct_phase + self.d.fluct_order * self.angle(t) - self.d.fluct_omega * t;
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
