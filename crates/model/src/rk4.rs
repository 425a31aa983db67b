//! Classical fixed-step RK4 (Kutta 1901; e.g. Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! Table 1.2), written over [`Real`], and the one divergence test of every run.
//!
//! The integrator knows nothing of Cardan joints: it steps any right-hand side `f(t, y, dy)`
//! of a fixed-size state ([`OdeSystem`]). [`Driveline`] and [`Ramped`] are the driveline's
//! [`rhs`] as such a system; the scalar run ([`crate::integrate`]) and the batch
//! ([`crate::batch`]) both step them with [`rk4_step`].

use crate::driveline::{rhs, rhs_from, Aux, Derived, Phases, State, N_STATE};
use crate::params::MAX_ANGLE_RAD;
use crate::real::Real;

/// A first-order system dy/dt = f(t, y) of `N` values, evaluated over the number type `T`.
///
/// What a step's stages can share is computed once per step from the step's start
/// ([`OdeSystem::Base`]: the driveline's [`Phases`], whose sines and cosines each stage turns
/// by its small increment instead of computing them afresh).
///
/// Implementations mark their methods `#[inline(always)]`, so that a SIMD kernel compiled
/// with wider target features inlines the whole step (a closure would not inherit them).
pub trait OdeSystem<T: Real, const N: usize> {
    /// What an evaluation returns besides the derivative.
    type Aux;
    /// What the evaluations of one step share, of its start.
    type Base: Copy;
    /// The [`OdeSystem::Base`] of a step starting at time `t` \[s\] in state `y`.
    fn base(&self, t: T, y: &[T; N]) -> Self::Base;
    /// [`OdeSystem::base`] written into `base` in place (a kernel keeps one base and refills
    /// it every step, rather than moving a new one into place).
    #[inline(always)]
    fn rebase(&self, t: T, y: &[T; N], base: &mut Self::Base) {
        *base = self.base(t, y);
    }
    /// Writes f(t, y) into `dy`, from the `base` of the step (t, y) lies in.
    fn eval_from(&self, base: &Self::Base, t: T, y: &[T; N], dy: &mut [T; N]) -> Self::Aux;
    /// Called after a step's first stage, which is evaluated at the base's own point: the later
    /// stages are not (the driveline's [`Phases`] then turn their angles from it).
    #[inline(always)]
    fn past_start(&self, _base: &mut Self::Base) {}
    /// Writes f(t, y) into `dy`: [`OdeSystem::eval_from`] of its own base, which is the first
    /// stage of a step from (t, y) bit for bit.
    #[inline(always)]
    fn eval(&self, t: T, y: &[T; N], dy: &mut [T; N]) -> Self::Aux {
        let base = self.base(t, y);
        self.eval_from(&base, t, y, dy)
    }
}

/// The driveline of [`rhs`] as an [`OdeSystem`].
#[derive(Debug, Clone, Copy)]
pub struct Driveline<'a, T>(pub &'a Derived<T>);

impl<T: Real> OdeSystem<T, N_STATE> for Driveline<'_, T> {
    type Aux = Aux<T>;
    type Base = Phases<T>;
    #[inline(always)]
    fn base(&self, t: T, y: &State<T>) -> Phases<T> {
        Phases::of(self.0, t, y)
    }
    #[inline(always)]
    fn rebase(&self, t: T, y: &State<T>, base: &mut Phases<T>) {
        base.fill(self.0, t, y);
    }
    #[inline(always)]
    fn eval_from(&self, base: &Phases<T>, t: T, y: &State<T>, dy: &mut State<T>) -> Aux<T> {
        rhs_from(self.0, base, t, y, dy)
    }
    #[inline(always)]
    fn past_start(&self, base: &mut Phases<T>) {
        base.at_base = false;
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

    /// The pinion's quasi-static motion on the ramp at `t` \[s\]: its angle \[rad\] and speed
    /// \[rad/s\] when the driveline follows the ramp without vibrating (docs/model.md §4b,
    /// §10), the reference its torsion and speed fluctuation are measured about:
    ///
    /// - the rigid rotation the governor gives the whole driveline (inertia J_eq, §4):
    ///   θ_ref − e, e the governor's lag, J_eq·e'' + Kp·e' + Ki·e = J_eq·Ω'(t) from rest, so
    ///   the rigid acceleration is α = (Kp·e' + Ki·e)/J_eq (e → a/ω_c² on the ramp, 0 after);
    /// - less the shafts' wind-up under the torque that accelerates what lies beyond them,
    ///   α·(D1/k1 + D2/k2 + D3/k3), D3 = J6 + (J7 + J8 + J9)/i², D2 = J4 + J5 + D3,
    ///   D1 = J2 + J3 + D2 (the brakes' torque is constant; the Cardan ratios taken as 1).
    ///
    /// Without a ramp (or before it) this is the uniform rotation Ω·t at Ω.
    pub fn pinion_reference(&self, t: f64) -> (f64, f64) {
        let d = self.d;
        let ratio = d.lambda_p / d.lambda_g;
        let d3 =
            1.0 / d.inv_j6 + (1.0 / d.inv_j7 + 1.0 / d.inv_j8 + 1.0 / d.inv_j9) * ratio * ratio;
        let d2 = d.j4 + d.j5 + d3;
        let d1 = d.j2 + d.j3 + d2;
        let j_eq = d.j_fw + d.j1 + d1;
        let compliance = d1 / d.k1 + d2 / d.k2 + d3 / d.k3;
        let lag = GovernorLag {
            wc2: d.ki / j_eq,
            two_zeta_wc: d.kp / j_eq,
        };
        // the acceleration a switches on at the ramp's start and off at its end
        let on = t - self.start_s;
        let off = on - d.ramp_duration_s;
        let (e_on, de_on) = lag.step(on);
        let (e_off, de_off) = lag.step(off);
        let e = d.ramp_accel * (e_on - e_off);
        let de = d.ramp_accel * (de_on - de_off);
        let ramp_accel = if on > 0.0 && off <= 0.0 {
            d.ramp_accel
        } else {
            0.0
        };
        let (c, w2) = (lag.two_zeta_wc, lag.wc2);
        let alpha = c * de + w2 * e;
        // α' = c·e'' + ω_c²·e', e'' = Ω' − α
        let dalpha = c * (ramp_accel - alpha) + w2 * de;
        (
            self.angle(t) - e - compliance * alpha,
            self.omega(t) - de - compliance * dalpha,
        )
    }
}

/// The rigid driveline's governor lag, e'' + 2ζ_c·ω_c·e' + ω_c²·e = u(τ), u a unit step at
/// τ = 0 (docs/model.md §4b).
struct GovernorLag {
    /// ω_c² = Ki/J_eq \[1/s²\].
    wc2: f64,
    /// 2ζ_c·ω_c = Kp/J_eq \[1/s\].
    two_zeta_wc: f64,
}

impl GovernorLag {
    /// (e, e') at τ \[s\] after the step, per unit of acceleration \[s², s\]; (0, 0) before it.
    /// The homogeneous solution is exp(A·τ) of A = [[0, 1], [−ω_c², −2ζ_c·ω_c]], written as
    /// e^{μτ}·(C·I + S·(A − μI)) with μ = −ζ_c·ω_c, δ² = μ² − ω_c², C = cosh δτ and
    /// S = sinh(δτ)/δ (cos and sin/|δ| for δ² < 0), so every damping ratio, critical and
    /// overdamped included, takes one formula; ω_c = 0 (no governor) leaves e = τ²/2.
    fn step(&self, tau: f64) -> (f64, f64) {
        if tau <= 0.0 {
            return (0.0, 0.0);
        }
        if self.wc2 <= 0.0 {
            // no integral action: e'' + 2ζω·e' = 1 (ζω = 0 too when ω_c = 0)
            let c = self.two_zeta_wc;
            if c <= 0.0 {
                return (0.5 * tau * tau, tau);
            }
            let decay = (-c * tau).exp();
            return ((tau - (1.0 - decay) / c) / c, (1.0 - decay) / c);
        }
        let mu = -0.5 * self.two_zeta_wc;
        let delta_sq = mu * mu - self.wc2;
        // e^{μτ}·C and e^{μτ}·S, without overflow for a strongly overdamped governor
        let (ec, es) = if delta_sq > 0.0 {
            let delta = delta_sq.sqrt();
            let (fast, slow) = (((mu - delta) * tau).exp(), ((mu + delta) * tau).exp());
            (0.5 * (slow + fast), 0.5 * (slow - fast) / delta)
        } else if delta_sq < 0.0 {
            let w = (-delta_sq).sqrt();
            let decay = (mu * tau).exp();
            (decay * (w * tau).cos(), decay * (w * tau).sin() / w)
        } else {
            let decay = (mu * tau).exp();
            (decay, decay * tau)
        };
        // x(τ) = x_ss + exp(Aτ)·(0 − x_ss), x_ss = (1/ω_c², 0)
        let e = (1.0 - (ec - mu * es)) / self.wc2;
        let de = es;
        (e, de)
    }
}

impl OdeSystem<f64, N_STATE> for Ramped<'_> {
    type Aux = Aux<f64>;
    /// Nothing shared: the ramp moves Ω and the ripple's phase within the step, so every
    /// evaluation is the plain [`rhs`] at its own time.
    type Base = ();
    #[inline(always)]
    fn base(&self, _: f64, _: &State<f64>) {}
    #[inline(always)]
    fn eval_from(&self, _: &(), t: f64, y: &State<f64>, dy: &mut State<f64>) -> Aux<f64> {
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
/// [`rk4_first_stage`] then [`rk4_later_stages`]; a caller that samples each step's start
/// (y(t), f(t, y)) calls the two itself, sampling between them, and so needs no copy of y(t).
#[inline(always)]
pub fn rk4_step<T: Real, const N: usize, S: OdeSystem<T, N>>(
    sys: &S,
    t: T,
    h: T,
    y: &mut [T; N],
    k1: &mut [T; N],
) -> S::Aux {
    let mut base = sys.base(t, y);
    let aux = sys.eval_from(&base, t, y, k1);
    sys.past_start(&mut base);
    rk4_later_stages(sys, &base, t, h, y, k1);
    aux
}

/// The first stage of an RK4 step from `(t, y)`: the step's base into `base` (in place), and
/// f(t, y) into `k1`; `y` is left as it is. [`rk4_later_stages`] completes the step.
#[inline(always)]
pub fn rk4_first_stage<T: Real, const N: usize, S: OdeSystem<T, N>>(
    sys: &S,
    t: T,
    y: &[T; N],
    k1: &mut [T; N],
    base: &mut S::Base,
) -> S::Aux {
    sys.rebase(t, y, base);
    let aux = sys.eval_from(base, t, y, k1);
    sys.past_start(base);
    aux
}

/// The later three stages of the RK4 step of size `h` from `(t, y)`, whose first stage left
/// f(t, y) in `k1` and the step's `base`: writes y(t + h) into `y`.
///
/// Where [`Real::STAGES_WRITTEN_OUT`], the three stages are written out, each inlining the
/// right-hand side; elsewhere they are one loop around one evaluation, a third of the code
/// to compile. Both are the same arithmetic in the same order (bitwise the same step, tested
/// by the scalar/batch agreement at every width).
#[inline(always)]
pub fn rk4_later_stages<T: Real, const N: usize, S: OdeSystem<T, N>>(
    sys: &S,
    base: &S::Base,
    t: T,
    h: T,
    y: &mut [T; N],
    k1: &[T; N],
) {
    let half = h * T::splat(0.5);
    let mut stages = Stages {
        h,
        half,
        tmp: [T::splat(0.0); N],
        acc: [T::splat(0.0); N],
        k: [T::splat(0.0); N],
    };
    for i in 0..N {
        stages.tmp[i] = half.mul_add(k1[i], y[i]);
    }
    if T::STAGES_WRITTEN_OUT {
        sys.eval_from(base, t + half, &stages.tmp, &mut stages.k);
        stages.combine(1, y, k1);
        sys.eval_from(base, t + half, &stages.tmp, &mut stages.k);
        stages.combine(2, y, k1);
        sys.eval_from(base, t + h, &stages.tmp, &mut stages.k);
        stages.combine(3, y, k1);
    } else {
        for stage in 1..4 {
            let at = if stage == 3 { t + h } else { t + half };
            sys.eval_from(base, at, &stages.tmp, &mut stages.k);
            stages.combine(stage, y, k1);
        }
    }
}

/// The work arrays of RK4's later stages: the next stage's state `tmp`, the weighted sum of
/// the slopes so far `acc`, the latest slope `k`.
struct Stages<T, const N: usize> {
    h: T,
    half: T,
    tmp: [T; N],
    acc: [T; N],
    k: [T; N],
}

impl<T: Real, const N: usize> Stages<T, N> {
    /// Folds stage `stage`'s slope `k` (1 to 3) in: the next stage's state, or y(t + h)
    /// into `y` after the third.
    #[inline(always)]
    fn combine(&mut self, stage: usize, y: &mut [T; N], k1: &[T; N]) {
        let two = T::splat(2.0);
        match stage {
            1 => {
                for i in 0..N {
                    self.acc[i] = two.mul_add(self.k[i], k1[i]);
                    self.tmp[i] = self.half.mul_add(self.k[i], y[i]);
                }
            }
            2 => {
                for i in 0..N {
                    self.acc[i] = two.mul_add(self.k[i], self.acc[i]);
                    self.tmp[i] = self.h.mul_add(self.k[i], y[i]);
                }
            }
            _ => {
                let sixth = self.h * T::splat(1.0 / 6.0);
                for i in 0..N {
                    y[i] = sixth.mul_add(self.acc[i] + self.k[i], y[i]);
                }
            }
        }
    }
}

/// [`rk4_step`] on `f64`, compiled with the `fma` target feature where the CPU has it
/// ([`crate::real::has_fma`]): the same bits either way, each fused multiply–add one
/// instruction instead of a call. The scalar runs step with it.
#[inline]
pub fn rk4_step_f64<const N: usize, S: OdeSystem<f64, N>>(
    sys: &S,
    t: f64,
    h: f64,
    y: &mut [f64; N],
    k1: &mut [f64; N],
) -> S::Aux {
    #[cfg(target_arch = "x86_64")]
    if crate::real::has_fma() {
        // SAFETY: the CPU has FMA, the one feature `fused_step` enables.
        return unsafe { fused_step(sys, t, h, y, k1) };
    }
    rk4_step(sys, t, h, y, k1)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn fused_step<const N: usize, S: OdeSystem<f64, N>>(
    sys: &S,
    t: f64,
    h: f64,
    y: &mut [f64; N],
    k1: &mut [f64; N],
) -> S::Aux {
    rk4_step(sys, t, h, y, k1)
}

/// [`rhs`] on `f64`, compiled with the `fma` target feature where the CPU has it (as
/// [`rk4_step_f64`]): the scalar evaluations outside a step (the averaged Jacobian).
#[inline]
pub fn rhs_f64(d: &Derived<f64>, t: f64, y: &State<f64>, dy: &mut State<f64>) -> Aux<f64> {
    #[cfg(target_arch = "x86_64")]
    if crate::real::has_fma() {
        // SAFETY: the CPU has FMA, the one feature `fused_rhs` enables.
        return unsafe { fused_rhs(d, t, y, dy) };
    }
    rhs(d, t, y, dy)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn fused_rhs(d: &Derived<f64>, t: f64, y: &State<f64>, dy: &mut State<f64>) -> Aux<f64> {
    rhs(d, t, y, dy)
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
