//! The sines and cosines an RK4 step's stages share (docs/model.md §7f): computed by the kernel
//! at the step's start, turned by each later stage's small increment.

use crate::real::Real;

/// Angles in [`Phases`].
pub const N_PHASES: usize = 5;

/// Largest turn |δ| \[rad\] by which [`Phases::at`] rotates a base angle's sine and cosine:
/// the omitted terms of its series are below 3e-19 there. A larger turn takes the sine and
/// cosine kernel itself.
pub const MAX_TURN_RAD: f64 = 0.0625;

/// The sines and cosines of the right-hand side's angles
/// ([`phase_angles`](crate::driveline::phase_angles)) at the start of an RK4 step, from which
/// each stage's are turned (docs/model.md §7f): the stages' angles lie within a few 1e-2 rad
/// of the step's, and a turn by δ costs a short series where the kernel costs a reduction and
/// two polynomials.
#[derive(Debug, Clone, Copy)]
pub struct Phases<T> {
    /// The base angles \[rad\].
    pub angle: [T; N_PHASES],
    /// Their sines.
    pub sin: [T; N_PHASES],
    /// Their cosines.
    pub cos: [T; N_PHASES],
    /// Whether evaluations are at the base's own (t, y): [`Phases::at`] then gives the base's
    /// values as they are ([`Phases::fill_angles`] sets it; [`OdeSystem::past_start`] clears
    /// it).
    ///
    /// [`OdeSystem::past_start`]: crate::rk4::OdeSystem::past_start
    pub at_base: bool,
}

impl<T: Real> Phases<T> {
    /// Phases of no angle yet (zeros), at their base: to be filled.
    #[inline(always)]
    pub fn blank() -> Self {
        let zero = [T::splat(0.0); N_PHASES];
        Self {
            angle: zero,
            sin: zero,
            cos: zero,
            at_base: true,
        }
    }

    /// Makes `angle` \[rad\] the base, its sines and cosines by the kernel, in place.
    #[inline(always)]
    pub fn fill_angles(&mut self, angle: [T; N_PHASES]) {
        self.angle = angle;
        for i in 0..N_PHASES {
            (self.sin[i], self.cos[i]) = self.angle[i].sin_cos();
        }
        self.at_base = true;
    }

    /// (sin x, cos x) of the angle `x` of slot `i`, turned from the base by δ = x − base:
    /// sin x = s + (c·sin δ + s·(cos δ − 1)), cos x = c + (c·(cos δ − 1) − s·sin δ), the
    /// series of sin δ to δ⁹ and of cos δ − 1 to δ⁸. δ is exact (Sterbenz: x and the base are
    /// within a factor 2 of each other), and δ = 0 gives the base's values bit for bit. A lane
    /// whose |δ| exceeds [`MAX_TURN_RAD`] (or is not finite) takes the kernel instead.
    #[inline(always)]
    pub fn at(&self, i: usize, x: T) -> (T, T) {
        let (s, c) = (self.sin[i], self.cos[i]);
        if self.at_base {
            // the evaluation at the base's own point (an RK4 step's first stage)
            return (s, c);
        }
        let delta = x - self.angle[i];
        let z = delta * delta;
        let sin_d = delta
            * z.mul_add(
                z.mul_add(
                    z.mul_add(T::splat(1.0 / 362_880.0), T::splat(-1.0 / 5_040.0)),
                    T::splat(1.0 / 120.0),
                ),
                T::splat(-1.0 / 6.0),
            )
            .mul_add(z, T::splat(1.0));
        let cos_d_m1 = z * z
            .mul_add(
                z.mul_add(T::splat(1.0 / 40_320.0), T::splat(-1.0 / 720.0)),
                T::splat(1.0 / 24.0),
            )
            .mul_add(z, T::splat(-0.5));
        let sin_x = s + c.mul_add(sin_d, s * cos_d_m1);
        let cos_x = c + c.mul_add(cos_d_m1, -(s * sin_d));
        let near = delta.abs().le(T::splat(MAX_TURN_RAD));
        if T::mask_all(near) {
            (sin_x, cos_x)
        } else {
            let (sin_k, cos_k) = x.sin_cos();
            (T::select(near, sin_x, sin_k), T::select(near, cos_x, cos_k))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::Lanes;

    /// Phases whose five slots all have the base angle `x0`, by the kernel.
    fn phases_at(x0: f64) -> Phases<f64> {
        let (s, c) = Real::sin_cos(x0);
        Phases {
            angle: [x0; N_PHASES],
            sin: [s; N_PHASES],
            cos: [c; N_PHASES],
            at_base: false,
        }
    }

    /// A stage's sine and cosine turned from its step's base (docs/model.md §7f) agree with
    /// libm's of the same angle over base angles to 1e6 rad and every turn up to
    /// `MAX_TURN_RAD`, as closely as the kernel itself does: within 2⁻⁵²·max(|v|, 1/2) of
    /// libm's value v (measured: 1.0 of that unit for both).
    #[test]
    fn turned_phases_agree_with_libm() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut worst_turned, mut worst_kernel) = (0.0f64, 0.0f64);
        for n in 0..300_000 {
            let x0 = (2.0 * uniform() - 1.0) * [10.0, 1e3, 1e6][n % 3];
            let x = x0 + (2.0 * uniform() - 1.0) * MAX_TURN_RAD;
            let base = phases_at(x0);
            let (s, c) = base.at(n % N_PHASES, x);
            let (ks, kc) = Real::sin_cos(x);
            let err = |a: f64, b: f64| (a - b).abs() / (f64::EPSILON * b.abs().max(0.5));
            worst_turned = worst_turned.max(err(s, x.sin())).max(err(c, x.cos()));
            worst_kernel = worst_kernel.max(err(ks, x.sin())).max(err(kc, x.cos()));
        }
        assert!(
            worst_turned <= 1.0,
            "{worst_turned} (kernel {worst_kernel})"
        );
        assert!(worst_kernel <= 1.0, "{worst_kernel}");
    }

    /// A turn of zero gives the base's values bit for bit; a turn past `MAX_TURN_RAD` (or an
    /// angle that is not finite) is the kernel's own answer, lane by lane.
    #[test]
    fn turns_of_zero_and_past_the_limit_are_exact() {
        for x0 in [-1234.5678, -1.0, 0.3, 2.0, 987_654.321] {
            let base = phases_at(x0);
            let (s, c) = Real::sin_cos(x0);
            let turned = base.at(0, x0);
            assert_eq!(turned.0.to_bits(), s.to_bits(), "{x0}");
            assert_eq!(turned.1.to_bits(), c.to_bits(), "{x0}");
            for x in [x0 + 1.01 * MAX_TURN_RAD, x0 - 0.5, x0 + 3.0] {
                let (ts, tc) = base.at(2, x);
                let (ks, kc) = Real::sin_cos(x);
                assert_eq!(
                    (ts.to_bits(), tc.to_bits()),
                    (ks.to_bits(), kc.to_bits()),
                    "{x}"
                );
            }
            let (ns, nc) = base.at(1, f64::NAN);
            assert!(ns.is_nan() && nc.is_nan());
        }
        // lanes: one lane past the limit takes the kernel, its neighbours stay turned
        let x0 = [0.1, 10.0, 100.0, 1000.0];
        let base = Phases::<crate::lanes::F64x<4>> {
            angle: [crate::lanes::F64x::from_fn(|l| x0[l]); N_PHASES],
            sin: [crate::lanes::F64x::from_fn(|l| Real::sin_cos(x0[l]).0); N_PHASES],
            cos: [crate::lanes::F64x::from_fn(|l| Real::sin_cos(x0[l]).1); N_PHASES],
            at_base: false,
        };
        let x = [0.1 + 0.01, 10.0 + 0.5, 100.0 - 0.02, 1000.0];
        let (s, c) = base.at(3, crate::lanes::F64x::from_fn(|l| x[l]));
        for l in 0..4 {
            let alone = phases_at(x0[l]).at(3, x[l]);
            assert_eq!(
                (s.lane(l).to_bits(), c.lane(l).to_bits()),
                (alone.0.to_bits(), alone.1.to_bits()),
                "lane {l}"
            );
        }
    }
}
