//! Floquet multipliers of the periodic orbits (docs/model.md §7b, §7d) against references
//! that do not go through the engine's `floquet` module.
//!
//! - **The linear time-invariant limit** (straight joints, no mesh ripple, no transmission
//!   error, no motor ripple, teeth in contact): the state matrix A is built by hand from the
//!   parameters and the equations of docs/model.md (§3–§6, the governor of §4), checked
//!   against central differences of `rhs`; its eigenvalues λ give the multipliers exactly,
//!   R(λ·dt)^N for the RK4 map (R the RK4 stability polynomial) and exp(λ·T_p) for the flow.
//! - **The exact derivative of the discrete map**: RK4 over forward-mode dual numbers
//!   ([`Dual`], an implementation of `Real`), which differentiates the engine's own `rhs`
//!   step by step with no difference step at all.
//! - **Central differences** of the one-period map by the scalar RK4, at two step sizes.
//!
//! Eigenvalues are compared as whole sets, matched one to one, on S⁻¹·M·S (S the typical
//! sizes of the state values: the same eigenvalues, entries of one scale). Each tolerance
//! is stated with what was measured.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use drivesweep_model::batch::{
    simulate_batch, simulate_validated_from, validate_batch, BatchOptions, SetOutcome,
};
use drivesweep_model::driveline::idx;
use drivesweep_model::floquet::{floquet_of, monodromy, FloquetKind};
use drivesweep_model::rk4::Driveline;
use drivesweep_model::steady::weighted_norm;
use drivesweep_model::{
    initial_state, rhs, rk4_step, Derived, Params, Period, Real, Simulation, State, Status, N_DOF,
    N_STATE,
};
use faer::Mat;

// ---------------------------------------------------------------------------------------------
// Small complex arithmetic and eigenvalue sets
// ---------------------------------------------------------------------------------------------

/// A complex number (re, im).
#[derive(Debug, Clone, Copy, PartialEq)]
struct C(f64, f64);

impl C {
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn scale(self, s: f64) -> C {
        C(self.0 * s, self.1 * s)
    }
    /// exp(self).
    fn exp(self) -> C {
        let r = self.0.exp();
        C(r * self.1.cos(), r * self.1.sin())
    }
    /// self^n for a whole n, in polar form (n·arg, |·|^n).
    fn powu(self, n: u64) -> C {
        let (r, a) = (self.abs(), self.1.atan2(self.0));
        let n = n as f64;
        let rn = (n * r.ln()).exp();
        C(rn * (n * a).cos(), rn * (n * a).sin())
    }
    fn dist(self, o: C) -> f64 {
        (self.0 - o.0).hypot(self.1 - o.1)
    }
}

/// The typical size of each state value (the engine's weighted norm, `steady::weighted_norm`):
/// angles and η 1e-6 rad, translations 1e-9 m, angular rates 1e-3 rad/s, translation rates
/// 1e-6 m/s.
fn typical(i: usize) -> f64 {
    match i {
        0..=6 | 30 => 1e-6,
        7..=14 => 1e-9,
        15..=21 => 1e-3,
        _ => 1e-6,
    }
}

/// S⁻¹·M·S with S = diag(typical sizes): the same eigenvalues, entries of one scale.
fn scaled(m: &Mat<f64>) -> Mat<f64> {
    Mat::<f64>::from_fn(m.nrows(), m.ncols(), |i, j| {
        m[(i, j)] * typical(j) / typical(i)
    })
}

/// Eigenvalues of `m` by faer's non-symmetric solver.
fn eigenvalues(m: &Mat<f64>) -> Vec<C> {
    m.eigenvalues()
        .expect("eigenvalues")
        .iter()
        .map(|z| C(z.re, z.im))
        .collect()
}

/// Matches two sets of eigenvalues one to one, greedily by the smallest remaining distance;
/// returns the pairs (a, b, |a − b|), largest distance first.
fn match_sets(a: &[C], b: &[C]) -> Vec<(C, C, f64)> {
    assert_eq!(a.len(), b.len());
    let mut pairs = Vec::new();
    let (mut used_a, mut used_b) = (vec![false; a.len()], vec![false; b.len()]);
    for _ in 0..a.len() {
        let mut best = (usize::MAX, usize::MAX, f64::INFINITY);
        for i in (0..a.len()).filter(|&i| !used_a[i]) {
            for j in (0..b.len()).filter(|&j| !used_b[j]) {
                let d = a[i].dist(b[j]);
                if d < best.2 || best.0 == usize::MAX {
                    best = (i, j, d);
                }
            }
        }
        used_a[best.0] = true;
        used_b[best.1] = true;
        pairs.push((a[best.0], b[best.1], best.2));
    }
    pairs.sort_by(|x, y| y.2.total_cmp(&x.2));
    pairs
}

/// The largest distance of [`match_sets`].
fn set_distance(a: &[C], b: &[C]) -> f64 {
    match_sets(a, b)[0].2
}

/// The largest |μ| apart from the multiplier nearest 1 (the neutral η + θ1 direction).
fn leading(mu: &[C]) -> C {
    let neutral = (0..mu.len())
        .min_by(|&a, &b| mu[a].dist(C(1.0, 0.0)).total_cmp(&mu[b].dist(C(1.0, 0.0))))
        .unwrap();
    (0..mu.len())
        .filter(|&i| i != neutral)
        .map(|i| mu[i])
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap()
}

// ---------------------------------------------------------------------------------------------
// The one-period map by the scalar RK4, and its derivatives
// ---------------------------------------------------------------------------------------------

/// The period map P(x): `period.steps` RK4 steps of `period.dt_s` from t = 0, rigid rotation
/// removed. Also returns min and max of x_n over the stage-0 samples.
fn period_map(d: &Derived<f64>, period: &Period, x: &State<f64>) -> (State<f64>, f64, f64) {
    let sys = Driveline(d);
    let mut y = *x;
    let mut k1 = [0.0; N_STATE];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..period.steps {
        let t = k as f64 * period.dt_s;
        let aux = rk4_step(&sys, t, period.dt_s, &mut y, &mut k1);
        lo = lo.min(aux.mesh_disp);
        hi = hi.max(aux.mesh_disp);
    }
    period.unwind(&mut y);
    (y, lo, hi)
}

/// ∂P/∂x about `x` by central differences, column j from x ± `factor`·typical(j)·e_j; also
/// the extremes of x_n over every probe trajectory.
fn central_monodromy(
    d: &Derived<f64>,
    period: &Period,
    x: &State<f64>,
    factor: f64,
) -> (Mat<f64>, f64, f64) {
    let mut m = Mat::<f64>::zeros(N_STATE, N_STATE);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for j in 0..N_STATE {
        let h = factor * typical(j);
        let (mut xp, mut xm) = (*x, *x);
        xp[j] += h;
        xm[j] -= h;
        let (pp, lo_p, hi_p) = period_map(d, period, &xp);
        let (pm, lo_m, hi_m) = period_map(d, period, &xm);
        lo = lo.min(lo_p).min(lo_m);
        hi = hi.max(hi_p).max(hi_m);
        // the actual steps, (x + h) − x and x − (x − h), as rounded
        let step = (xp[j] - x[j]) + (x[j] - xm[j]);
        for i in 0..N_STATE {
            m[(i, j)] = (pp[i] - pm[i]) / step;
        }
    }
    (m, lo, hi)
}

// ---------------------------------------------------------------------------------------------
// Forward-mode dual numbers: the exact derivative of the discrete RK4 map
// ---------------------------------------------------------------------------------------------

/// A value and its derivatives along the [`N_STATE`] initial-state directions. The value
/// part is computed by the `f64` operations of [`Real`] (the engine's own kernels), so the
/// trajectory is the scalar one; the derivative part is the chain rule, so a period of RK4
/// steps over `Dual` gives ∂P/∂x of the discrete map with no finite-difference step at all.
#[derive(Debug, Clone, Copy)]
struct Dual {
    v: f64,
    d: [f64; N_STATE],
}

impl Dual {
    fn map(self, dv: f64) -> Dual {
        Dual {
            v: 0.0,
            d: self.d.map(|x| x * dv),
        }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline(always)]
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            d: std::array::from_fn(|i| self.d[i] + o.d[i]),
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    #[inline(always)]
    fn sub(self, o: Dual) -> Dual {
        Dual {
            v: self.v - o.v,
            d: std::array::from_fn(|i| self.d[i] - o.d[i]),
        }
    }
}
impl Mul for Dual {
    type Output = Dual;
    // the product rule adds
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(always)]
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            d: std::array::from_fn(|i| self.d[i] * o.v + self.v * o.d[i]),
        }
    }
}
impl Div for Dual {
    type Output = Dual;
    // the quotient rule subtracts and multiplies
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(always)]
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual {
            v: q,
            d: std::array::from_fn(|i| (self.d[i] - q * o.d[i]) / o.v),
        }
    }
}
impl Neg for Dual {
    type Output = Dual;
    #[inline(always)]
    fn neg(self) -> Dual {
        Dual {
            v: -self.v,
            d: self.d.map(|x| -x),
        }
    }
}
impl AddAssign for Dual {
    #[inline(always)]
    fn add_assign(&mut self, o: Dual) {
        *self = *self + o;
    }
}
impl SubAssign for Dual {
    #[inline(always)]
    fn sub_assign(&mut self, o: Dual) {
        *self = *self - o;
    }
}
impl MulAssign for Dual {
    #[inline(always)]
    fn mul_assign(&mut self, o: Dual) {
        *self = *self * o;
    }
}

impl Real for Dual {
    type Mask = bool;
    fn splat(v: f64) -> Self {
        Dual {
            v,
            d: [0.0; N_STATE],
        }
    }
    fn sqrt(self) -> Self {
        let s = <f64 as Real>::sqrt(self.v);
        Dual {
            v: s,
            ..self.map(0.5 / s)
        }
    }
    fn mul_add(self, a: Self, b: Self) -> Self {
        Dual {
            v: self.v.mul_add(a.v, b.v),
            d: std::array::from_fn(|i| self.d[i] * a.v + self.v * a.d[i] + b.d[i]),
        }
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = <f64 as Real>::sin_cos(self.v);
        (
            Dual {
                v: s,
                ..self.map(c)
            },
            Dual {
                v: c,
                ..self.map(-s)
            },
        )
    }
    fn sin(self) -> Self {
        // the value as the f64 path computes it (its own kernel), the slope cos x
        let (_, c) = <f64 as Real>::sin_cos(self.v);
        Dual {
            v: <f64 as Real>::sin(self.v),
            ..self.map(c)
        }
    }
    fn atan(self) -> Self {
        Dual {
            v: <f64 as Real>::atan(self.v),
            ..self.map(1.0 / (1.0 + self.v * self.v))
        }
    }
    fn abs(self) -> Self {
        if self.v < 0.0 {
            -self
        } else {
            self
        }
    }
    fn min(self, o: Self) -> Self {
        if o.v < self.v {
            o
        } else {
            self
        }
    }
    fn max(self, o: Self) -> Self {
        if o.v > self.v {
            o
        } else {
            self
        }
    }
    fn gt(self, o: Self) -> bool {
        self.v > o.v
    }
    fn lt(self, o: Self) -> bool {
        self.v < o.v
    }
    fn le(self, o: Self) -> bool {
        self.v <= o.v
    }
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    fn is_finite(self) -> bool {
        self.v.is_finite() && self.d.iter().all(|x| x.is_finite())
    }
    fn mask_and(a: bool, b: bool) -> bool {
        a && b
    }
    fn mask_all(m: bool) -> bool {
        m
    }
}

/// ∂P/∂x about `x` of the discrete map (RK4 over [`Dual`]): exact to rounding, no step.
fn tangent_monodromy(d: &Derived<f64>, period: &Period, x: &State<f64>) -> Mat<f64> {
    let dd: Derived<Dual> = Derived::pack(std::slice::from_ref(d), |it| {
        Dual::splat(it.next().expect("one set"))
    });
    let sys = Driveline(&dd);
    let mut y: State<Dual> = std::array::from_fn(|i| {
        let mut z = Dual::splat(x[i]);
        z.d[i] = 1.0;
        z
    });
    let mut k1 = [Dual::splat(0.0); N_STATE];
    let h = Dual::splat(period.dt_s);
    for k in 0..period.steps {
        let t = Dual::splat(k as f64 * period.dt_s);
        rk4_step(&sys, t, h, &mut y, &mut k1);
    }
    Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| y[i].d[j])
}

// ---------------------------------------------------------------------------------------------
// The linear time-invariant limit, built from the physics
// ---------------------------------------------------------------------------------------------

/// The default set made linear and time-invariant about its rigid rotation: straight joints,
/// no mesh-stiffness ripple, no transmission error, no motor ripple. The mean torque (50 N·m)
/// keeps the teeth on the driving flank (checked along every trajectory used).
fn lti_params() -> Params {
    let mut p = Params::default();
    p.alpha1_deg = 0.0;
    p.alpha2_deg = 0.0;
    p.alpha3_deg = 0.0;
    p.mesh_ripple_amp_1 = 0.0;
    p.te_amp_1_um = 0.0;
    p.fluct_torque_nm = 0.0;
    p
}

/// The state matrix A of the LTI limit, x' = A·x + b, built from the parameters by the
/// equations of docs/model.md §3–§6 and §4's governor — not from the engine's `Derived`:
///
/// - M = diag(J_fw + J1, J2 + J3, J4 + J5, J6, J7, J8, J9, mP ×3, mG ×3, mm ×2) (§8; with
///   g' = 1 the joint-output inertias add to their inputs, §4);
/// - K: the five shafts k1…k5 between their nodes, the bearings kPX…kGZ and the support kY,
///   kZ to ground, the mesh k_m·w·wᵀ with w = ∂x_n/∂q (§5, §8);
/// - C: the same pattern with c1…c5, cPX…cGZ, cY, cZ and c_m·w·wᵀ (Eq. 26, damping always
///   on while in contact), plus the governor's Kp on θ1 (T_m = … + Kp·(Ω − θ1') + Ki·η);
/// - the governor integral: θ1'' gains Ki·η/M11, and η' = Ω − θ1'.
fn lti_state_matrix(p: &Params) -> Mat<f64> {
    use idx::*;
    let rad = |deg: f64| deg.to_radians();
    // §5: mesh geometry from the axis offset
    let r_eps = p.offset_ref_mm / rad(p.pinion_spiral_ref_deg - p.gear_spiral_deg).sin();
    let beta1 = rad(p.gear_spiral_deg) + (p.axis_offset_mm / r_eps).asin();
    let r1 = p.pinion_radius_ref_mm * 1e-3 * rad(p.pinion_spiral_ref_deg).cos() / beta1.cos();
    let (an, d1) = (rad(p.pressure_angle_deg), rad(p.pinion_pitch_cone_deg));
    let n = [
        an.cos() * beta1.sin() * d1.cos() + an.sin() * d1.sin(),
        an.cos() * beta1.sin() * d1.sin() - an.sin() * d1.cos(),
        an.cos() * beta1.cos(),
    ];
    let lambda_p = r1 * n[2];
    let lambda_g = lambda_p * p.gear_teeth / p.pinion_teeth;
    let (mp, mg) = (p.pinion_mass_kg, p.gear_mass_kg);
    let km = p.mesh_stiffness_n_per_m;
    let cm = 2.0 * p.mesh_damping_ratio * (km / (1.0 / mp + 1.0 / mg)).sqrt();
    // §4: governor gains on the inertia seen at the motor
    let i = p.gear_teeth / p.pinion_teeth;
    let j_eq = p.flywheel_inertia_kgm2
        + p.j1_kgm2
        + p.j2_kgm2
        + p.j3_kgm2
        + p.j4_kgm2
        + p.j5_kgm2
        + p.j6_kgm2
        + (p.j7_kgm2 + p.j8_kgm2 + p.j9_kgm2) / (i * i);
    let wc = std::f64::consts::TAU * p.governor_bandwidth_hz;
    let kp = 2.0 * p.governor_damping_ratio * wc * j_eq;
    let ki = wc * wc * j_eq;
    // §6, Eq. 4: the support's series spring
    let (kb, kbush) = (p.bracket_stiffness_n_per_mm, p.bushing_stiffness_n_per_mm);
    let ks = kb * kbush / (kb + kbush) * 1e3;
    assert!(
        p.shaft_damping_ratio.is_nan(),
        "the LTI set uses Table 1's c1…c5"
    );

    let mass = [
        p.flywheel_inertia_kgm2 + p.j1_kgm2,
        p.j2_kgm2 + p.j3_kgm2,
        p.j4_kgm2 + p.j5_kgm2,
        p.j6_kgm2,
        p.j7_kgm2,
        p.j8_kgm2,
        p.j9_kgm2,
        mp,
        mp,
        mp,
        mg,
        mg,
        mg,
        p.support_mass_kg,
        p.support_mass_kg,
    ];
    let mut k = [[0.0; N_DOF]; N_DOF];
    let mut c = [[0.0; N_DOF]; N_DOF];
    let pair = |m: &mut [[f64; N_DOF]; N_DOF], a: usize, b: usize, s: f64| {
        m[a][a] += s;
        m[b][b] += s;
        m[a][b] -= s;
        m[b][a] -= s;
    };
    let shafts = [
        (THETA1, THETA3, p.k1_nm_per_rad, p.c1_nms_per_rad),
        (THETA3, THETA5, p.k2_nm_per_rad, p.c2_nms_per_rad),
        (THETA5, THETA_P, p.k3_nm_per_rad, p.c3_nms_per_rad),
        (THETA_G, THETA_L, p.k4_nm_per_rad, p.c4_nms_per_rad),
        (THETA_G, THETA_R, p.k5_nm_per_rad, p.c5_nms_per_rad),
    ];
    for (a, b, ks_, cs) in shafts {
        pair(&mut k, a, b, ks_);
        pair(&mut c, a, b, cs);
    }
    let ground = [
        (
            XP,
            p.pinion_bearing_kx_n_per_m,
            p.pinion_bearing_cx_ns_per_m,
        ),
        (
            YP,
            p.pinion_bearing_ky_n_per_m,
            p.pinion_bearing_cy_ns_per_m,
        ),
        (
            ZP,
            p.pinion_bearing_kz_n_per_m,
            p.pinion_bearing_cz_ns_per_m,
        ),
        (XG, p.gear_bearing_kx_n_per_m, p.gear_bearing_cx_ns_per_m),
        (YG, p.gear_bearing_ky_n_per_m, p.gear_bearing_cy_ns_per_m),
        (ZG, p.gear_bearing_kz_n_per_m, p.gear_bearing_cz_ns_per_m),
        (YM, ks, p.support_damping_y_ns_per_m),
        (ZM, ks, p.support_damping_z_ns_per_m),
    ];
    for (a, kg, cg) in ground {
        k[a][a] += kg;
        c[a][a] += cg;
    }
    let mut w = [0.0; N_DOF];
    w[THETA_P] = lambda_p;
    w[THETA_G] = -lambda_g;
    for axis in 0..3 {
        w[XP + axis] = n[axis];
        w[XG + axis] = -n[axis];
    }
    for a in 0..N_DOF {
        for b in 0..N_DOF {
            k[a][b] += km * w[a] * w[b];
            c[a][b] += cm * w[a] * w[b];
        }
    }
    c[THETA1][THETA1] += kp;

    let mut a = Mat::<f64>::zeros(N_STATE, N_STATE);
    for r in 0..N_DOF {
        a[(r, r + N_DOF)] = 1.0;
        for s in 0..N_DOF {
            a[(r + N_DOF, s)] = -k[r][s] / mass[r];
            a[(r + N_DOF, s + N_DOF)] = -c[r][s] / mass[r];
        }
    }
    a[(THETA1 + N_DOF, ETA)] = ki / mass[THETA1];
    a[(ETA, THETA1 + N_DOF)] = -1.0;
    a
}

/// ∂f/∂y of `rhs` at (t, y) by central differences of `factor`·typical(j).
fn rhs_jacobian(d: &Derived<f64>, t: f64, y: &State<f64>, factor: f64) -> Mat<f64> {
    let mut a = Mat::<f64>::zeros(N_STATE, N_STATE);
    let (mut fp, mut fm) = ([0.0; N_STATE], [0.0; N_STATE]);
    for j in 0..N_STATE {
        let h = factor * typical(j);
        let (mut yp, mut ym) = (*y, *y);
        yp[j] += h;
        ym[j] -= h;
        rhs(d, t, &yp, &mut fp);
        rhs(d, t, &ym, &mut fm);
        let step = yp[j] - ym[j];
        for i in 0..N_STATE {
            a[(i, j)] = (fp[i] - fm[i]) / step;
        }
    }
    a
}

/// The RK4 amplification of one step for y' = λ·y: R(z) = 1 + z + z²/2 + z³/6 + z⁴/24, z = λ·dt.
fn rk4_factor(lambda: C, dt: f64) -> C {
    let z = lambda.scale(dt);
    let z2 = z.mul(z);
    let z3 = z2.mul(z);
    let z4 = z3.mul(z);
    C(1.0, 0.0)
        .add(z)
        .add(z2.scale(0.5))
        .add(z3.scale(1.0 / 6.0))
        .add(z4.scale(1.0 / 24.0))
}

/// Newton's method on P(x) − x with the exact tangent of the discrete map, η + θ1 held at its
/// value in `x0` (P − I is singular along that conserved direction, so its row is replaced by
/// the conservation law, as docs/model.md §7b does). Returns the orbit and its weighted
/// residual norm (`steady::weighted_norm`).
fn newton_orbit(d: &Derived<f64>, period: &Period, x0: &State<f64>) -> (State<f64>, f64) {
    use faer::linalg::solvers::Solve;
    let mut x = *x0;
    let mut norm = f64::INFINITY;
    for _ in 0..12 {
        let (px, _, _) = period_map(d, period, &x);
        let r: State<f64> = std::array::from_fn(|i| px[i] - x[i]);
        norm = weighted_norm(&r);
        if norm < 1e-3 {
            break;
        }
        let m = tangent_monodromy(d, period, &x);
        let mut b = Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| {
            m[(i, j)] - f64::from(u8::from(i == j))
        });
        let mut minus_r = Mat::<f64>::from_fn(N_STATE, 1, |i, _| -r[i]);
        for j in 0..N_STATE {
            b[(idx::ETA, j)] = 0.0;
        }
        b[(idx::ETA, idx::ETA)] = 1.0;
        b[(idx::ETA, idx::THETA1)] = 1.0;
        minus_r[(idx::ETA, 0)] = 0.0;
        let s = b.partial_piv_lu().solve(&minus_r);
        for i in 0..N_STATE {
            x[i] += s[(i, 0)];
        }
    }
    (x, norm)
}

/// A parameter set from overrides of the defaults, validated with the default setting.
fn params(overrides: &[(&str, f64)]) -> Params {
    let mut p = Params::default();
    for (name, value) in overrides {
        p.set(name, *value).unwrap();
    }
    p.validate(&Simulation::default()).unwrap();
    p
}

/// The default setting with the Floquet verdict on (`floquet` = 1).
fn floquet_sim() -> Simulation {
    let mut sim = Simulation::default();
    sim.floquet = 1.0;
    sim
}

/// The engine's outcome of `p` on the batch path with the Floquet verdict on, checked to be
/// a period-1 orbit with its state and verdict.
fn engine_outcome(p: &Params) -> SetOutcome {
    let o = simulate_batch(&[*p], &floquet_sim(), &BatchOptions::default()).unwrap()[0];
    assert_eq!(o.status, Status::Ok, "{:?}", o.info);
    assert_eq!(o.info.period_multiple, Some(1));
    assert!(o.orbit.is_some() && o.info.floquet.is_some());
    o
}

/// `(P(x) − x)` in the weighted norm.
fn residual(d: &Derived<f64>, period: &Period, x: &State<f64>) -> f64 {
    let (px, _, _) = period_map(d, period, x);
    weighted_norm(&std::array::from_fn(|i| px[i] - x[i]))
}

// ---------------------------------------------------------------------------------------------
// The engine's multipliers against a reference
// ---------------------------------------------------------------------------------------------

/// The engine's finite-difference steps (`floquet::probe_step`, crate-private), copied so
/// that the tests can scale them: angles and η 1e-7 rad, translations 1e-10 m, angular rates
/// 1e-4 rad/s, translation rates 1e-6 m/s.
fn engine_step(i: usize) -> f64 {
    match i {
        0..=6 | 30 => 1e-7,
        7..=14 => 1e-10,
        15..=21 => 1e-4,
        _ => 1e-6,
    }
}

/// Central differences of the map, column j from x ± engine_step(j)·e_j: the engine's verdict
/// scheme (checked equal to `floquet::monodromy`).
fn engine_central(d: &Derived<f64>, period: &Period, x: &State<f64>) -> Mat<f64> {
    let mut m = Mat::<f64>::zeros(N_STATE, N_STATE);
    for j in 0..N_STATE {
        let h = engine_step(j);
        let (mut xp, mut xm) = (*x, *x);
        xp[j] += h;
        xm[j] -= h;
        let ((plus, _, _), (minus, _, _)) =
            (period_map(d, period, &xp), period_map(d, period, &xm));
        for i in 0..N_STATE {
            m[(i, j)] = (plus[i] - minus[i]) / (2.0 * h);
        }
    }
    m
}

/// Forward differences of the map, column j from x + `scale`·engine_step(j)·e_j (the scheme
/// of the engine's Newton steps).
fn forward_monodromy(d: &Derived<f64>, period: &Period, x: &State<f64>, scale: f64) -> Mat<f64> {
    let (base, _, _) = period_map(d, period, x);
    let mut m = Mat::<f64>::zeros(N_STATE, N_STATE);
    for j in 0..N_STATE {
        let h = scale * engine_step(j);
        let mut xp = *x;
        xp[j] += h;
        let (end, _, _) = period_map(d, period, &xp);
        for i in 0..N_STATE {
            m[(i, j)] = (end[i] - base[i]) / h;
        }
    }
    m
}

/// The kind of a leading multiplier, by the engine's rule read from its definition: a complex
/// pair, else the sign of the real multiplier.
fn kind_of(mu: C) -> FloquetKind {
    if mu.1.abs() > 1e-7 * mu.abs() {
        FloquetKind::NeimarkSacker
    } else if mu.0 >= 0.0 {
        FloquetKind::Fold
    } else {
        FloquetKind::PeriodDoubling
    }
}

/// The engine's monodromy at `x` against the `reference` multipliers: all 31 eigenvalues to
/// `set_tol`, `floquet_of`'s max_abs to `lead_tol` and its kind; with an outcome of the batch
/// (whose orbit `x` is), its verdict is the one of `monodromy` at that orbit. Returns the
/// measured set and leading errors.
fn check_engine(
    name: &str,
    d: &Derived<f64>,
    period: &Period,
    x: &State<f64>,
    outcome: Option<&SetOutcome>,
    reference: &[C],
    set_tol: f64,
    lead_tol: f64,
) -> (f64, f64) {
    let m = monodromy(d, period, x);
    let engine = eigenvalues(&m);
    let e_set = set_distance(&engine, reference);
    let verdict = floquet_of(&m).expect("a verdict");
    let lead = leading(reference);
    let e_lead = (verdict.max_abs - lead.abs()).abs();
    eprintln!(
        "{name}: engine's monodromy vs reference: {e_set:.1e} (31 multipliers), max_abs \
         {:.9} vs {:.9} ({e_lead:.1e}), {:?}",
        verdict.max_abs,
        lead.abs(),
        verdict.kind
    );
    assert!(
        e_set <= set_tol,
        "{name}: {:?}",
        match_sets(&engine, reference)[0]
    );
    assert!(e_lead <= lead_tol, "{name}: {verdict:?} vs {lead:?}");
    assert_eq!(verdict.kind, kind_of(lead), "{name}");
    if let Some(o) = outcome {
        let batch = o.info.floquet.expect("the batch's verdict");
        assert!(
            (batch.max_abs - verdict.max_abs).abs() <= 1e-12 && batch.kind == verdict.kind,
            "{name}: batch {batch:?}, monodromy at its orbit {verdict:?}"
        );
    }
    (e_set, e_lead)
}

// ---------------------------------------------------------------------------------------------
// 1. The linear time-invariant limit
// ---------------------------------------------------------------------------------------------

/// The hand-built A is the Jacobian of the engine's `rhs` in the LTI limit, at the rigid
/// rotation and at a later phase of it (time invariance), by central differences of 100
/// typical sizes (rhs is affine there, so only rounding separates them: measured 9e-15 of
/// each row's largest entry, in typical-size units). The §8 mass and stiffness agree too, and
/// the rigid rotation is the orbit: P(x0) = x0 to rounding.
#[test]
fn lti_state_matrix_is_the_jacobian_of_rhs() {
    use idx::*;
    let p = lti_params();
    p.validate(&Simulation::default()).unwrap();
    let d = Derived::new(&p);
    let a = lti_state_matrix(&p);
    let y0 = initial_state(&d);
    let gear_speed = d.omega * p.pinion_teeth / p.gear_teeth;
    for t in [0.0, 0.0137] {
        let mut y = y0;
        for i in [THETA1, THETA3, THETA5, THETA_P] {
            y[i] += d.omega * t;
        }
        for i in [THETA_G, THETA_L, THETA_R] {
            y[i] += gear_speed * t;
        }
        let fd = scaled(&rhs_jacobian(&d, t, &y, 100.0));
        let hand = scaled(&a);
        let mut worst = 0.0f64;
        for i in 0..N_STATE {
            let row = (0..N_STATE).map(|j| hand[(i, j)].abs()).fold(0.0, f64::max);
            for j in 0..N_STATE {
                let e = (fd[(i, j)] - hand[(i, j)]).abs() / row;
                assert!(
                    e <= 1e-11,
                    "t = {t}: A[{i}][{j}] hand {:e}, rhs {:e}",
                    a[(i, j)],
                    fd[(i, j)] * typical(i) / typical(j)
                );
                worst = worst.max(e);
            }
        }
        eprintln!("t = {t} s: hand-built A vs central differences of rhs: {worst:.1e} of the row");
    }
    let (mass, k) = drivesweep_model::modes::mass_and_stiffness(&p);
    for r in 0..N_DOF {
        for s in 0..N_DOF {
            let kk = -a[(r + N_DOF, s)] * mass[r];
            assert!((kk - k[r][s]).abs() <= 1e-12 * k[r][r].abs(), "K[{r}][{s}]");
        }
    }
    let period = Period::of(&p, Simulation::default().dt_s).unwrap();
    let r = residual(&d, &period, &y0);
    assert!(r <= 1e-4, "the rigid rotation is not periodic: {r:e}");
}

/// The multipliers of the LTI limit at the default step: the discrete map of RK4 on
/// x' = A·x is R(A·dt)^N exactly, so its multipliers are R(λ·dt)^N for the eigenvalues λ of
/// the hand-built A (computed on S⁻¹·A·S: raw A, whose entries span 1e-1…1e9, loses 8e-4 in λ).
/// The whole set of 31 must match: the exact tangent of the map to 1e-10 (measured 2e-11),
/// central differences of 100 typical sizes to 1e-8 (measured 1.3e-9; the teeth stay in
/// contact on every probe trajectory, so the map is affine and the differences exact but for
/// rounding). RK4 at dt_s = 1e-5 s is itself 5.7e-4 from exp(λ·T_p) on the lightly damped
/// gear mode at 3.4 kHz (|μ| = 0.039): that comparison is the next test's, at a smaller step.
#[test]
fn lti_multipliers_are_those_of_rk4_on_the_state_matrix() {
    let p = lti_params();
    let sim = Simulation::default();
    p.validate(&sim).unwrap();
    let d = Derived::new(&p);
    let period = Period::of(&p, sim.dt_s).unwrap();
    let lambda = eigenvalues(&scaled(&lti_state_matrix(&p)));
    let discrete: Vec<C> = lambda
        .iter()
        .map(|&l| rk4_factor(l, period.dt_s).powu(period.steps))
        .collect();
    let exact: Vec<C> = lambda
        .iter()
        .map(|l| l.scale(period.period_s).exp())
        .collect();
    let truncation = discrete
        .iter()
        .zip(&exact)
        .map(|(a, b)| a.dist(*b))
        .fold(0.0, f64::max);
    eprintln!(
        "RK4 at dt = {:e} s: largest |R(λdt)^N − exp(λT)| = {truncation:.1e}",
        period.dt_s
    );

    let x0 = initial_state(&d);
    let tangent = eigenvalues(&scaled(&tangent_monodromy(&d, &period, &x0)));
    let e_tangent = set_distance(&tangent, &discrete);
    let (m, lo, _) = central_monodromy(&d, &period, &x0, 100.0);
    assert!(
        lo > d.half_backlash,
        "a probe separated the teeth: x_n {lo:e}"
    );
    let central = eigenvalues(&scaled(&m));
    let e_central = set_distance(&central, &discrete);
    eprintln!("LTI, dt 1e-5: tangent {e_tangent:.1e}, central {e_central:.1e}");
    assert!(
        e_tangent <= 1e-10,
        "{:?}",
        match_sets(&tangent, &discrete)[0]
    );
    assert!(
        e_central <= 1e-8,
        "{:?}",
        match_sets(&central, &discrete)[0]
    );
    // closed forms: the neutral rigid rotation's multiplier is 1; the wheels' antisymmetric
    // mode (θL = −θR, θG at rest: J8·θL'' + c4·θL' + k4·θL = 0, both half shafts equal) has
    // λ = −c4/(2·J8) ± i·sqrt(k4/J8 − (c4/(2·J8))²), and it leads
    assert!(discrete.iter().any(|z| z.dist(C(1.0, 0.0)) < 1e-12));
    let sigma = p.c4_nms_per_rad / (2.0 * p.j8_kgm2);
    let wheel = C(-sigma, (p.k4_nm_per_rad / p.j8_kgm2 - sigma * sigma).sqrt());
    assert!(lambda.iter().any(|l| l.dist(wheel) <= 1e-9 * wheel.abs()));
    let lead = leading(&central);
    let expected = (-sigma * period.period_s).exp();
    assert!(
        (lead.abs() - expected).abs() <= 1e-8,
        "{lead:?} vs |μ| {expected}"
    );
}

/// At dt_s = 5e-7 s (80,000 steps a period) RK4 is within 4e-9 of exp(λ·T_p) for every
/// mode (RK4's error goes as dt⁴: 5.7e-4 at 1e-5 s), so central differences of the map, of
/// 300 typical sizes (the teeth still in contact on every probe: the map is affine and a large
/// step only beats rounding, which grows with the step count), match exp(λ·T_p) of the
/// hand-built A, all 31 multipliers, to 1e-8 (measured 3.6e-9, the truncation; 9e-10 from
/// R(λ·dt)^N).
#[test]
fn lti_multipliers_are_exp_of_the_state_matrix() {
    let p = lti_params();
    let mut sim = Simulation::default();
    sim.dt_s = 5e-7;
    p.validate(&sim).unwrap();
    let d = Derived::new(&p);
    let period = Period::of(&p, sim.dt_s).unwrap();
    let lambda = eigenvalues(&scaled(&lti_state_matrix(&p)));
    let exact: Vec<C> = lambda
        .iter()
        .map(|l| l.scale(period.period_s).exp())
        .collect();
    let truncation = lambda
        .iter()
        .map(|&l| {
            rk4_factor(l, period.dt_s)
                .powu(period.steps)
                .dist(l.scale(period.period_s).exp())
        })
        .fold(0.0, f64::max);
    let x0 = initial_state(&d);
    let (m, lo, _) = central_monodromy(&d, &period, &x0, 300.0);
    assert!(
        lo > d.half_backlash,
        "a probe separated the teeth: x_n {lo:e}"
    );
    let central = eigenvalues(&scaled(&m));
    let e = set_distance(&central, &exact);
    let discrete: Vec<C> = lambda
        .iter()
        .map(|&l| rk4_factor(l, period.dt_s).powu(period.steps))
        .collect();
    let e_discrete = set_distance(&central, &discrete);
    eprintln!("LTI, dt 5e-7: central vs R(λdt)^N {e_discrete:.1e}, x_n min {lo:.3e}");
    assert!(e_discrete <= 5e-9);
    eprintln!("LTI, dt 5e-7: RK4 truncation {truncation:.1e}, central vs exp(λT) {e:.1e}");
    assert!(truncation <= 5e-9);
    assert!(e <= 1e-8, "{:?}", match_sets(&central, &exact)[0]);
}

/// The engine's verdict monodromy (central differences) in the LTI limit, against R(λ·dt)^N
/// of the hand-built A. Its leading multiplier (what `floquet_max_abs` reports) is right to
/// 1e-8 (measured 6e-9 at the rigid rotation, 5e-9 on the rippled orbit), its 31 multipliers
/// to 1e-6 (measured 1.6e-7): the differences are exact here but for rounding (the map is
/// affine), and the map's angles, which turn through 2π a period, carry a few 1e-13 rad of
/// rounding (P(x0) − x0 of the rigid rotation is 3e-13 rad), which the angle steps of 1e-7
/// rad divide into about 1e-6 (halved by the central difference). Forward differences with
/// steps 100 times larger fall to 1.5e-7 too: the error is rounding over h. The batch's
/// verdict, with `floquet` = 1, on the LTI set plus the 5 N·m motor ripple (a forcing
/// that leaves ∂f/∂x, and so every multiplier, as it is) is exp(−T_p·c4/(2·J8)), the wheels'
/// mode, to 1e-7 (measured 5e-9).
#[test]
fn engine_multipliers_in_the_lti_limit() {
    let p = lti_params();
    let sim = Simulation::default();
    p.validate(&sim).unwrap();
    let d = Derived::new(&p);
    let period = Period::of(&p, sim.dt_s).unwrap();
    let lambda = eigenvalues(&scaled(&lti_state_matrix(&p)));
    let discrete: Vec<C> = lambda
        .iter()
        .map(|&l| rk4_factor(l, period.dt_s).powu(period.steps))
        .collect();
    let x0 = initial_state(&d);
    assert_eq!(
        engine_central(&d, &period, &x0),
        monodromy(&d, &period, &x0),
        "the copied scheme is the engine's"
    );
    check_engine("LTI", &d, &period, &x0, None, &discrete, 1e-6, 1e-8);
    let wider = eigenvalues(&scaled(&forward_monodromy(&d, &period, &x0, 100.0)));
    let e_wider = set_distance(&wider, &discrete);
    eprintln!("LTI: forward differences of 100 engine steps: {e_wider:.1e}");
    assert!(e_wider <= 1e-6);

    let mut forced = p;
    forced.fluct_torque_nm = 5.0;
    let fd = Derived::new(&forced);
    let a = scaled(&rhs_jacobian(&fd, 0.0137, &initial_state(&fd), 100.0));
    let hand = scaled(&lti_state_matrix(&forced));
    for i in 0..N_STATE {
        for j in 0..N_STATE {
            assert!((a[(i, j)] - hand[(i, j)]).abs() <= 1e-9 * (1.0 + hand[(i, j)].abs()));
        }
    }
    let o = engine_outcome(&forced);
    let x = o.orbit.unwrap();
    let (_, lo, _) = period_map(&fd, &period, &x);
    assert!(lo > fd.half_backlash);
    check_engine(
        "LTI + motor ripple",
        &fd,
        &period,
        &x,
        Some(&o),
        &discrete,
        5e-5,
        1e-8,
    );
    let sigma = p.c4_nms_per_rad / (2.0 * p.j8_kgm2);
    let batch = o.info.floquet.unwrap();
    assert!((batch.max_abs - (-sigma * period.period_s).exp()).abs() <= 1e-7);
    assert_eq!(batch.kind, FloquetKind::NeimarkSacker);
}

// ---------------------------------------------------------------------------------------------
// 2. Bent joints and mesh ripple: the default point
// ---------------------------------------------------------------------------------------------

/// The default point (joints 0.5°/0.1°/0.5°, ripple 0.1, TE 5 µm, motor ripple 5 N·m) on the
/// orbit the engine finds: central differences of 3 and 10 typical sizes and the exact
/// tangent of the discrete map give the same 31 multipliers to 1e-7 (measured 5e-8, 2e-8).
/// The engine's central differences match both to 1e-6 (measured 2.5e-7, on the cluster of
/// multipliers near 0; rounding, as in the LTI limit), its verdict's max_abs to 5e-8
/// (measured 3e-9), and the batch reports that verdict.
#[test]
fn default_orbit_multipliers_agree() {
    let p = Params::default();
    let d = Derived::new(&p);
    let period = Period::of(&p, Simulation::default().dt_s).unwrap();
    let o = engine_outcome(&p);
    let x = o.orbit.unwrap();
    assert!(residual(&d, &period, &x) <= 1e-2);
    let tangent = eigenvalues(&scaled(&tangent_monodromy(&d, &period, &x)));
    let mut sets = Vec::new();
    for factor in [3.0, 10.0] {
        let (m, lo, _) = central_monodromy(&d, &period, &x, factor);
        assert!(lo > d.half_backlash);
        let mu = eigenvalues(&scaled(&m));
        let e = set_distance(&mu, &tangent);
        eprintln!("default orbit: central {factor} vs tangent {e:.1e}");
        assert!(e <= 1e-7, "{:?}", match_sets(&mu, &tangent)[0]);
        sets.push(mu);
    }
    assert!(set_distance(&sets[0], &sets[1]) <= 1e-7);
    for (factor, mu) in [3.0, 10.0].iter().zip(&sets) {
        check_engine(
            &format!("default orbit, central {factor}"),
            &d,
            &period,
            &x,
            Some(&o),
            mu,
            1e-6,
            5e-8,
        );
    }
    let lead = leading(&tangent);
    eprintln!(
        "default orbit: leading multiplier {lead:?}, |μ| = {:.9}",
        lead.abs()
    );
    assert!(lead.abs() < 1.0);
}

// ---------------------------------------------------------------------------------------------
// 3. A separating orbit
// ---------------------------------------------------------------------------------------------

/// 5 N·m at 3000 rpm, the rest default (TE 5 µm, ripple 0.1, mesh damping on in the backlash):
/// the static mesh deflection, 2.1 µm, is below the transmission error's, and the teeth
/// separate for part of every period (x_n falls below b = 75 µm; checked on the orbit).
const SEPARATING: [(&str, f64); 2] = [("torque_nm", 5.0), ("speed_rpm", 3000.0)];

/// The map is differentiable across tooth separation: F_n = k_m(ψ)·f(x_n) + c_m·x_n' is
/// continuous in the state where x_n crosses ±b (f is continuous, only its slope jumps, and
/// the damping acts on both sides), so the flow's derivative is continuous too and the
/// variational equations need no jump (saltation) terms: differences of the map converge like
/// those of a smooth map. Central differences of 0.2 and 0.4 typical sizes and the exact
/// tangent of the discrete map agree on all 31 multipliers to 1e-6 (measured 2e-7, 7e-7); the
/// engine's central differences match them to 1e-6 (measured 5.4e-7, rounding as in the LTI
/// limit) and its verdict's max_abs to 1e-7 (measured 5e-10, 1.2e-8).
///
/// (With `mesh_damping_in_backlash` = 0 the force jumps by c_m·x_n' at |x_n| = b, and a step
/// of RK4 whose stage straddles the switch jumps by dt·Δf: the discrete map is then not even
/// continuous, and its differences depend on the step; not tested here.)
#[test]
fn separating_orbit_map_is_differentiable() {
    let p = params(&SEPARATING);
    let d = Derived::new(&p);
    let period = Period::of(&p, Simulation::default().dt_s).unwrap();
    let o = engine_outcome(&p);
    let x = o.orbit.unwrap();
    let (_, lo, hi) = period_map(&d, &period, &x);
    let b = d.half_backlash;
    eprintln!("separating orbit: x_n in [{lo:.3e}, {hi:.3e}] m, b = {b:e} m");
    assert!(
        lo < b && hi > b,
        "no separation: x_n in [{lo:e}, {hi:e}], b = {b:e}"
    );
    let tangent = eigenvalues(&scaled(&tangent_monodromy(&d, &period, &x)));
    let mut sets = Vec::new();
    for factor in [0.2, 0.4] {
        let (m, _, _) = central_monodromy(&d, &period, &x, factor);
        let mu = eigenvalues(&scaled(&m));
        let e = set_distance(&mu, &tangent);
        eprintln!("separating orbit: central {factor} vs tangent {e:.1e}");
        sets.push(mu);
    }
    for mu in &sets {
        assert!(
            set_distance(mu, &tangent) <= 1e-6,
            "{:?}",
            match_sets(mu, &tangent)[0]
        );
    }
    assert!(set_distance(&sets[0], &sets[1]) <= 1e-6);
    for (factor, mu) in [0.2, 0.4].iter().zip(&sets) {
        check_engine(
            &format!("separating orbit, central {factor}"),
            &d,
            &period,
            &x,
            Some(&o),
            mu,
            1e-6,
            1e-7,
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Unstable period-1 orbits
// ---------------------------------------------------------------------------------------------

/// Parametric resonance of the mesh stiffness: with ripple a1 = 0.5 the mesh frequency N1·Ω
/// at twice the 572 Hz (N1 = 10) or 628 Hz (N1 = 9) mode pumps it. With N1 = 9 the response
/// at N1·Ω/2 = 4.5 shaft orders flips sign every shaft period: a real multiplier below −1,
/// period doubling. With N1 = 10 it is at 5 orders, a whole one, and the multiplier is real
/// and above +1 (the shaft-period map cannot tell this mesh-order subharmonic from a fold).
/// Both orbits keep the teeth in contact (a smooth map). Kind and multiplier from the exact
/// tangent of the map, confirmed by central differences: the leading multiplier to 1e-8, the
/// whole set to 1e-6 (measured 7e-8: the ripple makes the map nonlinear in θP).
///
/// The engine started on such an orbit (`simulate_validated_from`, `floquet` = 1) keeps it,
/// reports it `unstable` with the right kind, and its max_abs matches central differences at
/// its orbit to 5e-7 (measured 8e-8, 7e-8; the whole set to 5e-6, measured 5.6e-7 and
/// 3.2e-7). (From the initial condition, or from 3 typical
/// sizes off the orbit, its search reaches the stable motion instead: the period-2 orbit at
/// 8380 rpm, and at 6940 rpm a coexisting stable period-1 orbit whose teeth graze the
/// backlash, max_abs 0.9716.)
/// An unstable orbit of the tests: its name, its overrides of the defaults and the sign of
/// its leading (real) multiplier.
struct Unstable {
    name: &'static str,
    overrides: [(&'static str, f64); 3],
    sign: f64,
}

const UNSTABLE: [Unstable; 2] = [
    Unstable {
        name: "period doubling",
        overrides: [
            ("pinion_teeth", 9.0),
            ("mesh_ripple_amp_1", 0.5),
            ("speed_rpm", 8380.0),
        ],
        sign: -1.0,
    },
    Unstable {
        name: "real, above 1",
        overrides: [
            ("pinion_teeth", 10.0),
            ("mesh_ripple_amp_1", 0.5),
            ("speed_rpm", 6940.0),
        ],
        sign: 1.0,
    },
];

#[test]
fn unstable_orbits_have_a_multiplier_outside_the_unit_circle() {
    for Unstable {
        name,
        overrides,
        sign,
    } in UNSTABLE
    {
        let p = params(&overrides);
        let d = Derived::new(&p);
        let period = Period::of(&p, Simulation::default().dt_s).unwrap();
        let (x, norm) = newton_orbit(&d, &period, &initial_state(&d));
        assert!(norm < 1e-3, "{name}: Newton did not converge ({norm:e})");
        let (_, lo, _) = period_map(&d, &period, &x);
        assert!(lo > d.half_backlash, "{name}: the teeth separate");
        let tangent = eigenvalues(&scaled(&tangent_monodromy(&d, &period, &x)));
        let lead = leading(&tangent);
        let (m, _, _) = central_monodromy(&d, &period, &x, 1.0);
        let central = eigenvalues(&scaled(&m));
        let e = set_distance(&central, &tangent);
        let e_lead = leading(&central).dist(lead);
        eprintln!(
            "{name}: {overrides:?}: leading μ = {:+.6} {:+.2e}i, central vs tangent: \
             {e:.1e} (set), {e_lead:.1e} (leading)",
            lead.0, lead.1
        );
        assert!(e <= 1e-6, "{name}: {:?}", match_sets(&central, &tangent)[0]);
        // The central differences' own error is rounding noise over h here: with the stages'
        // turned sines and cosines (docs/model.md §7f) their leading multiplier moved by
        // 2.6e-9–1.8e-8 from the tangent's as the differences' step went from 2 to 0.5 times
        // `typical` (6e-8 at 0.25), and by 3e-9 with every sine from the kernel.
        assert!(
            e_lead <= 3e-8,
            "{name}: {:?} vs {lead:?}",
            leading(&central)
        );
        assert!(lead.1 == 0.0 && lead.0 * sign > 1.01, "{name}: {lead:?}");

        // the engine, started on this orbit, keeps it and calls it unstable
        let sim = floquet_sim();
        let setting = validate_batch(&[p], &sim).unwrap();
        let o = simulate_validated_from(&[p], &[Some(x)], &setting, &BatchOptions::default())[0];
        assert_eq!(o.status, Status::Unstable, "{name}: {:?}", o.info);
        assert_eq!(o.info.period_multiple, Some(1));
        let y = o.orbit.unwrap();
        let moved = weighted_norm(&std::array::from_fn(|i| y[i] - x[i]));
        assert!(
            moved <= 1e-2,
            "{name}: the engine's orbit is {moved:e} away"
        );
        let kind = o.info.floquet.unwrap().kind;
        let want = if sign < 0.0 {
            FloquetKind::PeriodDoubling
        } else {
            FloquetKind::Fold
        };
        assert_eq!(kind, want, "{name}");
        let (central_y, _, _) = central_monodromy(&d, &period, &y, 1.0);
        check_engine(
            name,
            &d,
            &period,
            &y,
            Some(&o),
            &eigenvalues(&scaled(&central_y)),
            5e-6,
            5e-7,
        );
    }
}
