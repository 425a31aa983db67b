//! The driveline physics: derived quantities, the 31-value state, its initial condition and
//! the right-hand side (docs/model.md sections 2–7).
//!
//! [`Derived`] turns a [`Params`] set into the SI constants the equations use. [`rhs`] is the
//! right-hand side, written once over [`Real`] so that the scalar reference and the SIMD batch
//! evaluate the same expressions. Nothing here knows how the equations are stepped.

use crate::lanes::Lanes;
use crate::params::{Params, HARMONICS};
pub use crate::phases::{Phases, MAX_TURN_RAD, N_PHASES};
use crate::real::{atan_small_kernel, Real};

/// Number of state values: 15 coordinates, their 15 rates, and the governor integral η.
pub const N_STATE: usize = 31;
/// Number of coordinates (degrees of freedom).
pub const N_DOF: usize = 15;

/// A state vector: [`N_DOF`] coordinates, their rates, then η.
pub type State<T> = [T; N_STATE];

/// Index of each coordinate in the state; its rate is at `index + N_DOF`.
pub mod idx {
    /// θ1: motor + flywheel, input of joint 1 \[rad\].
    pub const THETA1: usize = 0;
    /// θ3: rear of the intermediate shaft, input of joint 2 \[rad\].
    pub const THETA3: usize = 1;
    /// θ5: rear of the main shaft, input of joint 3 \[rad\].
    pub const THETA5: usize = 2;
    /// θP: pinion \[rad\].
    pub const THETA_P: usize = 3;
    /// θG: ring gear + carrier \[rad\].
    pub const THETA_G: usize = 4;
    /// θL: left wheel \[rad\].
    pub const THETA_L: usize = 5;
    /// θR: right wheel \[rad\].
    pub const THETA_R: usize = 6;
    /// xP: pinion axial translation \[m\].
    pub const XP: usize = 7;
    /// yP \[m\].
    pub const YP: usize = 8;
    /// zP: pinion tangential translation \[m\].
    pub const ZP: usize = 9;
    /// xG \[m\].
    pub const XG: usize = 10;
    /// yG \[m\].
    pub const YG: usize = 11;
    /// zG \[m\].
    pub const ZG: usize = 12;
    /// ym: intermediate support, horizontal \[m\].
    pub const YM: usize = 13;
    /// zm: intermediate support, vertical \[m\].
    pub const ZM: usize = 14;
    /// η: integral of the speed error Ω − θ1' \[rad\].
    pub const ETA: usize = 30;
}

/// Names of the state values with their units, as used in output columns.
pub const STATE_NAMES: [&str; N_STATE] = [
    "theta1_rad",
    "theta3_rad",
    "theta5_rad",
    "theta_p_rad",
    "theta_g_rad",
    "theta_l_rad",
    "theta_r_rad",
    "x_p_m",
    "y_p_m",
    "z_p_m",
    "x_g_m",
    "y_g_m",
    "z_g_m",
    "y_m_m",
    "z_m_m",
    "theta1_rate_rad_per_s",
    "theta3_rate_rad_per_s",
    "theta5_rate_rad_per_s",
    "theta_p_rate_rad_per_s",
    "theta_g_rate_rad_per_s",
    "theta_l_rate_rad_per_s",
    "theta_r_rate_rad_per_s",
    "x_p_rate_m_per_s",
    "y_p_rate_m_per_s",
    "z_p_rate_m_per_s",
    "x_g_rate_m_per_s",
    "y_g_rate_m_per_s",
    "z_g_rate_m_per_s",
    "y_m_rate_m_per_s",
    "z_m_rate_m_per_s",
    "eta_rad",
];

macro_rules! derived {
    (scalars { $($(#[doc = $d:literal])+ $f:ident,)* } harmonics { $($(#[doc = $hd:literal])+ $h:ident,)* }) => {
        /// The constants of the equations for one parameter set (or one lane vector of sets),
        /// in SI units.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Derived<T> {
            $( $(#[doc = $d])+ pub $f: T, )*
            $( $(#[doc = $hd])+ pub $h: [T; HARMONICS], )*
            /// Number of mesh-stiffness ripple harmonics evaluated (highest nonzero index).
            pub n_ripple: usize,
            /// Number of transmission-error harmonics evaluated (highest nonzero index).
            pub n_te: usize,
        }

        impl Derived<f64> {
            /// Builds lane vectors from several scalar sets: `pack` receives, for each field,
            /// the sets' values in lane order. Harmonic counts are the sets' maxima.
            pub fn pack<L: Copy>(sets: &[Derived<f64>], mut pack: impl FnMut(&mut dyn Iterator<Item = f64>) -> L) -> Derived<L> {
                Derived {
                    $( $f: pack(&mut sets.iter().map(|d| d.$f)), )*
                    $( $h: std::array::from_fn(|i| pack(&mut sets.iter().map(|d| d.$h[i]))), )*
                    n_ripple: sets.iter().map(|d| d.n_ripple).max().unwrap_or(0),
                    n_te: sets.iter().map(|d| d.n_te).max().unwrap_or(0),
                }
            }

            /// Writes this set's constants into one lane of `target`: `put` stores a value in
            /// a lane vector. Harmonic counts become the larger of the two (a lane evaluates
            /// zero-amplitude harmonics bitwise as if it skipped them).
            pub fn write_lane<L>(&self, target: &mut Derived<L>, mut put: impl FnMut(&mut L, f64)) {
                $( put(&mut target.$f, self.$f); )*
                $( for i in 0..HARMONICS { put(&mut target.$h[i], self.$h[i]); } )*
                target.n_ripple = target.n_ripple.max(self.n_ripple);
                target.n_te = target.n_te.max(self.n_te);
            }
        }
    };
}

derived! {
    scalars {
        /// J_fw: flywheel inertia on θ1 [kg·m²].
        j_fw,
        /// J1 [kg·m²].
        j1,
        /// J2 [kg·m²].
        j2,
        /// J3 [kg·m²].
        j3,
        /// J4 [kg·m²].
        j4,
        /// J5 [kg·m²].
        j5,
        /// 1/J6 [1/(kg·m²)].
        inv_j6,
        /// 1/J7 [1/(kg·m²)].
        inv_j7,
        /// 1/J8 [1/(kg·m²)].
        inv_j8,
        /// 1/J9 [1/(kg·m²)].
        inv_j9,
        /// k1 [N·m/rad].
        k1,
        /// k2 [N·m/rad].
        k2,
        /// k3 [N·m/rad].
        k3,
        /// k4 [N·m/rad].
        k4,
        /// k5 [N·m/rad].
        k5,
        /// c1 [N·m·s/rad].
        c1,
        /// c2 [N·m·s/rad].
        c2,
        /// c3 [N·m·s/rad].
        c3,
        /// c4 [N·m·s/rad].
        c4,
        /// c5 [N·m·s/rad].
        c5,
        /// Joint 1: cos α1.
        cos_a1,
        /// Joint 1: sin α1.
        sin_a1,
        /// Joint 1: cos² α1 (of [`JointShape`]).
        cos_a1_sq,
        /// Joint 1: 1 − cos α1.
        one_minus_cos_a1,
        /// Joint 1: −2·cos α1·(1 − cos² α1), g'' = this·s·k/Q².
        curvature_a1,
        /// Joint 1: phase φ1 \[rad\].
        phi1,
        /// Joint 1: cos φ1.
        cos_phi1,
        /// Joint 1: sin φ1.
        sin_phi1,
        /// Joint 2: cos α2.
        cos_a2,
        /// Joint 2: sin α2.
        sin_a2,
        /// Joint 2: tan α2.
        tan_a2,
        /// Joint 2: cos² α2 (of [`JointShape`]).
        cos_a2_sq,
        /// Joint 2: 1 − cos α2.
        one_minus_cos_a2,
        /// Joint 2: −2·cos α2·(1 − cos² α2), g'' = this·s·k/Q².
        curvature_a2,
        /// Joint 2: phase φ2 \[rad\].
        phi2,
        /// Joint 2: cos φ2.
        cos_phi2,
        /// Joint 2: sin φ2.
        sin_phi2,
        /// Joint 3: cos α3.
        cos_a3,
        /// Joint 3: tan α3.
        tan_a3,
        /// Joint 3: cos² α3 (of [`JointShape`]).
        cos_a3_sq,
        /// Joint 3: 1 − cos α3.
        one_minus_cos_a3,
        /// Joint 3: −2·cos α3·(1 − cos² α3), g'' = this·s·k/Q².
        curvature_a3,
        /// Joint 3: phase φ3 \[rad\].
        phi3,
        /// Joint 3: cos φ3.
        cos_phi3,
        /// Joint 3: sin φ3.
        sin_phi3,
        /// Multiplier of the Cardan velocity terms J·g'·g''·θ'² (1; 0 only in the test that
        /// shows the energy check detects their absence).
        cardan_velocity_terms,
        /// Ω: commanded speed [rad/s].
        omega,
        /// Run-up (docs/model.md §4b): rise rate of the reference speed [rad/s²], 0 for none.
        ramp_accel,
        /// Run-up: duration of the ramp \[s\].
        ramp_duration_s,
        /// Highest reference speed of the run (Ω, or the run-up's end speed) [rad/s].
        omega_max,
        /// T0: mean motor torque [N·m].
        t0,
        /// Ta: fluctuating motor torque amplitude [N·m].
        ta,
        /// n_e·Ω: fluctuating torque angular frequency [rad/s].
        fluct_omega,
        /// φ_f \[rad\].
        fluct_phase,
        /// n_e: order of the fluctuating torque (the shaft order `fluct` of
        /// [`crate::orders::Order`]) [-].
        fluct_order,
        /// Kp: governor proportional gain [N·m·s/rad].
        kp,
        /// Ki: governor integral gain [N·m/rad].
        ki,
        /// T_b = T0·i/2: brake torque on each wheel [N·m].
        brake_torque,
        /// nx: line-of-action unit vector, X.
        nx,
        /// ny: line-of-action unit vector, Y.
        ny,
        /// nz: line-of-action unit vector, Z.
        nz,
        /// λP = R1·nz \[m\].
        lambda_p,
        /// λG = λP·N2/N1 \[m\].
        lambda_g,
        /// R1: pinion mean radius at the axis offset \[m\] (the length scale of the plausibility
        /// rule, [`crate::measures::Plausibility`]).
        r1,
        /// N1: mesh phase per pinion radian.
        n1,
        /// Mean mesh stiffness k_m [N/m].
        km,
        /// Mesh damping c_m [N·s/m].
        cm,
        /// Half backlash b \[m\].
        half_backlash,
        /// 1 when mesh damping acts inside the backlash, 0 when only in contact.
        damping_in_backlash,
        /// 1/mP [1/kg].
        inv_mp,
        /// 1/mG [1/kg].
        inv_mg,
        /// kPX [N/m].
        kpx,
        /// kPY [N/m].
        kpy,
        /// kPZ [N/m].
        kpz,
        /// kGX [N/m].
        kgx,
        /// kGY [N/m].
        kgy,
        /// kGZ [N/m].
        kgz,
        /// cPX [N·s/m].
        cpx,
        /// cPY [N·s/m].
        cpy,
        /// cPZ [N·s/m].
        cpz,
        /// cGX [N·s/m].
        cgx,
        /// cGY [N·s/m].
        cgy,
        /// cGZ [N·s/m].
        cgz,
        /// 1/mm: inverse support mass [1/kg].
        inv_mm,
        /// kY = kZ: support stiffness [N/m].
        ks,
        /// cY [N·s/m].
        cy,
        /// cZ [N·s/m].
        cz,
        /// 1/L1 = 1/(l1 − s) [1/m].
        inv_l1,
        /// 1/L2 = 1/s [1/m].
        inv_l2,
        /// 1/L3 = 1/(l2 + s) [1/m].
        inv_l3,
    }
    harmonics {
        /// Mesh-stiffness ripple amplitudes a_i.
        ripple_amp,
        /// cos φ_k,i.
        ripple_cos_phase,
        /// sin φ_k,i.
        ripple_sin_phase,
        /// Transmission-error amplitudes e_i \[m\].
        te_amp,
        /// cos φ_e,i.
        te_cos_phase,
        /// sin φ_e,i.
        te_sin_phase,
    }
}

/// Shaft stiffness from the tube geometry, Eq. 2: k = π·G·(D⁴ − d⁴)/(32·l) [N·m/rad].
pub fn tube_stiffness(shear_modulus_pa: f64, outer_m: f64, inner_m: f64, length_m: f64) -> f64 {
    std::f64::consts::PI * shear_modulus_pa * (outer_m.powi(4) - inner_m.powi(4))
        / (32.0 * length_m)
}

/// Viscous damping from a damping ratio, Eq. 3: c = 2ς·sqrt(k / (1/J_a + 1/J_b)).
pub fn damping_from_ratio(ratio: f64, k: f64, ja: f64, jb: f64) -> f64 {
    2.0 * ratio * (k / (1.0 / ja + 1.0 / jb)).sqrt()
}

/// Hypoid geometry that follows from the axis offset (docs/model.md §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshGeometry {
    /// Pinion mean spiral angle β1 = β2 + ε \[rad\].
    pub beta1: f64,
    /// Pinion mean radius R1 = R1_ref·cos β1_ref / cos β1 \[m\].
    pub r1: f64,
    /// Line-of-action unit vector (nx, ny, nz).
    pub n: [f64; 3],
    /// λP = R1·nz \[m\].
    pub lambda_p: f64,
    /// λG = λP·N2/N1 \[m\].
    pub lambda_g: f64,
}

impl MeshGeometry {
    /// The mesh geometry of a parameter set.
    pub fn new(p: &Params) -> Self {
        let r_eps = p.offset_radius_mm();
        let eps = (p.axis_offset_mm / r_eps).asin();
        let beta1 = p.gear_spiral_deg.to_radians() + eps;
        let beta1_ref = p.pinion_spiral_ref_deg.to_radians();
        let r1 = p.pinion_radius_ref_mm * 1e-3 * beta1_ref.cos() / beta1.cos();
        let (an, d1) = (
            p.pressure_angle_deg.to_radians(),
            p.pinion_pitch_cone_deg.to_radians(),
        );
        let nx = an.cos() * beta1.sin() * d1.cos() + an.sin() * d1.sin();
        let ny = an.cos() * beta1.sin() * d1.sin() - an.sin() * d1.cos();
        let nz = an.cos() * beta1.cos();
        let lambda_p = r1 * nz;
        Self {
            beta1,
            r1,
            n: [nx, ny, nz],
            lambda_p,
            lambda_g: lambda_p * p.gear_teeth / p.pinion_teeth,
        }
    }
}

/// Millimetres to metres.
const MM: f64 = 1e-3;

/// The shaft stiffnesses k1..k5 \[N·m/rad\]: k1 and k2 from the tube geometry when
/// `stiffness_from_geometry` is set, else as given.
fn shaft_stiffness(p: &Params) -> [f64; 5] {
    let (k1, k2) = if p.stiffness_from_geometry != 0.0 {
        let g = p.shear_modulus_gpa * 1e9;
        let (dd, d) = (p.tube_outer_diameter_mm * MM, p.tube_inner_diameter_mm * MM);
        (
            tube_stiffness(g, dd, d, p.intermediate_shaft_length_mm * MM),
            tube_stiffness(g, dd, d, p.main_shaft_length_mm * MM),
        )
    } else {
        (p.k1_nm_per_rad, p.k2_nm_per_rad)
    };
    [k1, k2, p.k3_nm_per_rad, p.k4_nm_per_rad, p.k5_nm_per_rad]
}

/// The shaft dampings c1..c5 \[N·m·s/rad\] of stiffnesses `k`: as given, or from
/// `shaft_damping_ratio` when it is set.
fn shaft_damping(p: &Params, [k1, k2, k3, k4, k5]: [f64; 5]) -> [f64; 5] {
    if p.shaft_damping_ratio.is_nan() {
        [
            p.c1_nms_per_rad,
            p.c2_nms_per_rad,
            p.c3_nms_per_rad,
            p.c4_nms_per_rad,
            p.c5_nms_per_rad,
        ]
    } else {
        let r = p.shaft_damping_ratio;
        [
            damping_from_ratio(r, k1, p.j1_kgm2, p.j2_kgm2),
            damping_from_ratio(r, k2, p.j3_kgm2, p.j4_kgm2),
            damping_from_ratio(r, k3, p.j5_kgm2, p.j6_kgm2),
            damping_from_ratio(r, k4, p.j7_kgm2, p.j8_kgm2),
            damping_from_ratio(r, k5, p.j7_kgm2, p.j9_kgm2),
        ]
    }
}

/// The drive's constants: the reference speed, the run-up ramp and the governor's gains.
struct Drive {
    omega: f64,
    ramp_accel: f64,
    ramp_duration_s: f64,
    omega_max: f64,
    kp: f64,
    ki: f64,
}

impl Drive {
    /// The drive of `p`, whose gear ratio is `ratio` = N2/N1.
    fn new(p: &Params, ratio: f64) -> Self {
        let rpm = std::f64::consts::TAU / 60.0;
        let runup = p.runup_rate_rpm_per_s > 0.0;
        // a run-up starts at its start speed (the reference Ω of the initial state and the
        // governor at t = 0); the ramp itself is `rk4::Ramped`
        let omega = if runup {
            p.runup_start_rpm
        } else {
            p.speed_rpm
        } * rpm;
        let j_eq = p.flywheel_inertia_kgm2
            + p.j1_kgm2
            + p.j2_kgm2
            + p.j3_kgm2
            + p.j4_kgm2
            + p.j5_kgm2
            + p.j6_kgm2
            + (p.j7_kgm2 + p.j8_kgm2 + p.j9_kgm2) / (ratio * ratio);
        let wc = std::f64::consts::TAU * p.governor_bandwidth_hz;
        Self {
            omega,
            ramp_accel: if runup {
                p.runup_rate_rpm_per_s * rpm
            } else {
                0.0
            },
            ramp_duration_s: if runup {
                (p.runup_end_rpm - p.runup_start_rpm) / p.runup_rate_rpm_per_s
            } else {
                0.0
            },
            omega_max: if runup { p.runup_end_rpm * rpm } else { omega },
            kp: 2.0 * p.governor_damping_ratio * wc * j_eq,
            ki: wc * wc * j_eq,
        }
    }
}

/// The support's constants: its series stiffness \[N/m\] and the inverse lever lengths
/// \[1/m\] about it.
struct Support {
    ks: f64,
    inv_l1: f64,
    inv_l2: f64,
    inv_l3: f64,
}

impl Support {
    fn new(p: &Params) -> Self {
        let ks = {
            let (kb, kbush) = (p.bracket_stiffness_n_per_mm, p.bushing_stiffness_n_per_mm);
            kb * kbush / (kb + kbush) * 1e3
        };
        let s = p.support_span_mm * MM;
        Self {
            ks,
            inv_l1: 1.0 / (p.intermediate_shaft_length_mm * MM - s),
            inv_l2: 1.0 / s,
            inv_l3: 1.0 / (p.main_shaft_length_mm * MM + s),
        }
    }
}

/// The mesh's harmonics: stiffness ripple and transmission error, amplitudes and phases, and
/// how many of each are non-zero.
struct MeshHarmonics {
    ripple_amp: [f64; HARMONICS],
    ripple_cos_phase: [f64; HARMONICS],
    ripple_sin_phase: [f64; HARMONICS],
    te_amp: [f64; HARMONICS],
    te_cos_phase: [f64; HARMONICS],
    te_sin_phase: [f64; HARMONICS],
    n_ripple: usize,
    n_te: usize,
}

impl MeshHarmonics {
    fn new(p: &Params) -> Self {
        let ripple_amp = p.mesh_ripple_amps();
        let ripple_phase = p.mesh_ripple_phases_deg().map(f64::to_radians);
        let te_amp = p.te_amps_um().map(|e| e * 1e-6);
        let te_phase = p.te_phases_deg().map(f64::to_radians);
        let highest = |a: &[f64; HARMONICS]| a.iter().rposition(|&v| v != 0.0).map_or(0, |i| i + 1);
        Self {
            ripple_amp,
            ripple_cos_phase: ripple_phase.map(f64::cos),
            ripple_sin_phase: ripple_phase.map(f64::sin),
            te_amp,
            te_cos_phase: te_phase.map(f64::cos),
            te_sin_phase: te_phase.map(f64::sin),
            n_ripple: highest(&ripple_amp),
            n_te: highest(&te_amp),
        }
    }
}

impl Derived<f64> {
    /// The constants of the equations for one parameter set. `p` should have passed
    /// [`Params::validate`].
    pub fn new(p: &Params) -> Self {
        let k = shaft_stiffness(p);
        let [k1, k2, k3, k4, k5] = k;
        let [c1, c2, c3, c4, c5] = shaft_damping(p, k);
        let ratio = p.gear_teeth / p.pinion_teeth;
        let drive = Drive::new(p, ratio);
        let mesh = MeshGeometry::new(p);
        let km = p.mesh_stiffness_n_per_m;
        let (mp, mg) = (p.pinion_mass_kg, p.gear_mass_kg);
        let support = Support::new(p);
        let (a1, a2, a3) = (
            p.alpha1_deg.to_radians(),
            p.alpha2_deg.to_radians(),
            p.alpha3_deg.to_radians(),
        );
        let (phi1, phi2, phi3) = (
            p.joint1_phase_deg.to_radians(),
            p.joint2_phase_deg.to_radians(),
            p.joint3_phase_deg.to_radians(),
        );
        let h = MeshHarmonics::new(p);
        let [s1, s2, s3] = [a1, a2, a3].map(|a| JointShape::of(a.cos()));
        Derived {
            j_fw: p.flywheel_inertia_kgm2,
            j1: p.j1_kgm2,
            j2: p.j2_kgm2,
            j3: p.j3_kgm2,
            j4: p.j4_kgm2,
            j5: p.j5_kgm2,
            inv_j6: 1.0 / p.j6_kgm2,
            inv_j7: 1.0 / p.j7_kgm2,
            inv_j8: 1.0 / p.j8_kgm2,
            inv_j9: 1.0 / p.j9_kgm2,
            k1,
            k2,
            k3,
            k4,
            k5,
            c1,
            c2,
            c3,
            c4,
            c5,
            cos_a1: a1.cos(),
            cos_a1_sq: s1.cos_sq,
            one_minus_cos_a1: s1.one_minus_cos,
            curvature_a1: s1.curvature,
            sin_a1: a1.sin(),
            phi1,
            cos_phi1: phi1.cos(),
            sin_phi1: phi1.sin(),
            cos_a2: a2.cos(),
            cos_a2_sq: s2.cos_sq,
            one_minus_cos_a2: s2.one_minus_cos,
            curvature_a2: s2.curvature,
            sin_a2: a2.sin(),
            tan_a2: a2.tan(),
            phi2,
            cos_phi2: phi2.cos(),
            sin_phi2: phi2.sin(),
            cos_a3: a3.cos(),
            cos_a3_sq: s3.cos_sq,
            one_minus_cos_a3: s3.one_minus_cos,
            curvature_a3: s3.curvature,
            tan_a3: a3.tan(),
            phi3,
            cos_phi3: phi3.cos(),
            sin_phi3: phi3.sin(),
            cardan_velocity_terms: 1.0,
            omega: drive.omega,
            t0: p.torque_nm,
            ta: p.fluct_torque_nm,
            ramp_accel: drive.ramp_accel,
            ramp_duration_s: drive.ramp_duration_s,
            omega_max: drive.omega_max,
            fluct_omega: p.fluct_order * drive.omega,
            fluct_order: p.fluct_order,
            fluct_phase: p.fluct_phase_deg.to_radians(),
            kp: drive.kp,
            ki: drive.ki,
            brake_torque: p.torque_nm * ratio / 2.0,
            nx: mesh.n[0],
            ny: mesh.n[1],
            nz: mesh.n[2],
            lambda_p: mesh.lambda_p,
            lambda_g: mesh.lambda_g,
            r1: mesh.r1,
            n1: p.pinion_teeth,
            km,
            cm: 2.0 * p.mesh_damping_ratio * (km / (1.0 / mp + 1.0 / mg)).sqrt(),
            half_backlash: p.backlash_mm * MM / 2.0,
            damping_in_backlash: p.mesh_damping_in_backlash,
            inv_mp: 1.0 / mp,
            inv_mg: 1.0 / mg,
            kpx: p.pinion_bearing_kx_n_per_m,
            kpy: p.pinion_bearing_ky_n_per_m,
            kpz: p.pinion_bearing_kz_n_per_m,
            kgx: p.gear_bearing_kx_n_per_m,
            kgy: p.gear_bearing_ky_n_per_m,
            kgz: p.gear_bearing_kz_n_per_m,
            cpx: p.pinion_bearing_cx_ns_per_m,
            cpy: p.pinion_bearing_cy_ns_per_m,
            cpz: p.pinion_bearing_cz_ns_per_m,
            cgx: p.gear_bearing_cx_ns_per_m,
            cgy: p.gear_bearing_cy_ns_per_m,
            cgz: p.gear_bearing_cz_ns_per_m,
            inv_mm: 1.0 / p.support_mass_kg,
            ks: support.ks,
            cy: p.support_damping_y_ns_per_m,
            cz: p.support_damping_z_ns_per_m,
            inv_l1: support.inv_l1,
            inv_l2: support.inv_l2,
            inv_l3: support.inv_l3,
            ripple_amp: h.ripple_amp,
            ripple_cos_phase: h.ripple_cos_phase,
            ripple_sin_phase: h.ripple_sin_phase,
            te_amp: h.te_amp,
            te_cos_phase: h.te_cos_phase,
            te_sin_phase: h.te_sin_phase,
            n_ripple: h.n_ripple,
            n_te: h.n_te,
        }
    }
}

/// A Cardan joint evaluated at its input angle (docs/model.md §2).
#[derive(Debug, Clone, Copy)]
pub struct CardanJoint<T> {
    /// g(θ): output angle \[rad\].
    pub g: T,
    /// g'(θ): velocity ratio.
    pub g1: T,
    /// g''(θ) [1/rad].
    pub g2: T,
    /// sin(θ + φ), cos(θ + φ): the input yoke angle.
    pub sin_in: T,
    /// cos(θ + φ).
    pub cos_in: T,
    /// cos(g(θ) + φ): the output yoke angle's cosine, = c·cos(θ+φ)/sqrt(Q).
    pub cos_out: T,
    /// sin(g(θ) + φ) = sin(θ+φ)/sqrt(Q).
    pub sin_out: T,
}

/// The constants of a joint's bend that its evaluation uses, of c = cos α: computed once per
/// set rather than in every right-hand side (the same values, bit for bit).
#[derive(Debug, Clone, Copy)]
pub struct JointShape<T> {
    /// c = cos α.
    pub cos: T,
    /// c².
    pub cos_sq: T,
    /// 1 − c.
    pub one_minus_cos: T,
    /// −2c·(1 − c²), rounded as (−2·c)·(1 − c·c).
    pub curvature: T,
}

impl<T: Real> JointShape<T> {
    /// The shape of a joint of bend cosine `c` = cos α.
    #[inline(always)]
    pub fn of(c: T) -> Self {
        let one = T::splat(1.0);
        Self {
            cos: c,
            cos_sq: c * c,
            one_minus_cos: one - c,
            curvature: T::splat(-2.0) * c * (one - c * c),
        }
    }
}

impl<T: Real> CardanJoint<T> {
    /// Evaluates a joint of bend cosine `c = cos α` and phase `phi` at input angle `theta`
    /// ([`CardanJoint::eval_shaped`] of [`JointShape::of`] `c`).
    #[inline(always)]
    pub fn eval(theta: T, c: T, phi: T, want_output_angle: bool) -> Self {
        let yoke = (theta + phi).sin_cos();
        Self::eval_shaped(theta, &JointShape::of(c), yoke, want_output_angle)
    }

    /// Evaluates a joint of bend `shape` at input angle `theta`, its input yoke at
    /// `(s, k)` = (sin(θ+φ), cos(θ+φ)), φ the joint's phase.
    ///
    /// g = θ + atan((1 − c)·s·k / (c·k² + s²)): continuous over any number of turns. With
    /// Q = c²k² + s² = c·(A − B·cos 2(θ+φ)), g' = c/Q and g'' = −2c(1 − c²)·s·k/Q², the forms
    /// of docs/model.md §2 rearranged exactly.
    #[inline(always)]
    pub fn eval_shaped(
        theta: T,
        shape: &JointShape<T>,
        (s, k): (T, T),
        want_output_angle: bool,
    ) -> Self {
        let c = shape.cos;
        let one = T::splat(1.0);
        let sk = s * k;
        let ss = s * s;
        let kk = k * k;
        // |(1 − c)·s·k / (c·k² + s²)| ≤ (1 − c)/(2√c), at most 0.0721 for α < 30°: the
        // short series of `atan_small_kernel` is exact to rounding there
        let g = theta + atan_small_kernel(shape.one_minus_cos * sk / c.mul_add(kk, ss));
        let q = shape.cos_sq.mul_add(kk, ss);
        let inv_q = one / q;
        let g1 = c * inv_q;
        let g2 = shape.curvature * sk * inv_q * inv_q;
        let (cos_out, sin_out) = if want_output_angle {
            let r = inv_q.sqrt();
            (c * k * r, s * r)
        } else {
            (T::splat(0.0), T::splat(0.0))
        };
        Self {
            g,
            g1,
            g2,
            sin_in: s,
            cos_in: k,
            cos_out,
            sin_out,
        }
    }
}

impl<T: Real> Derived<T> {
    /// The bends of joints 1, 2 and 3 as the right-hand side uses them.
    #[inline(always)]
    pub fn joint_shapes(&self) -> [JointShape<T>; 3] {
        [
            JointShape {
                cos: self.cos_a1,
                cos_sq: self.cos_a1_sq,
                one_minus_cos: self.one_minus_cos_a1,
                curvature: self.curvature_a1,
            },
            JointShape {
                cos: self.cos_a2,
                cos_sq: self.cos_a2_sq,
                one_minus_cos: self.one_minus_cos_a2,
                curvature: self.curvature_a2,
            },
            JointShape {
                cos: self.cos_a3,
                cos_sq: self.cos_a3_sq,
                one_minus_cos: self.one_minus_cos_a3,
                curvature: self.curvature_a3,
            },
        ]
    }
}

/// Quantities of one right-hand-side evaluation that the measures need besides the derivative.
#[derive(Debug, Clone, Copy)]
pub struct Aux<T> {
    /// x_n: relative mesh displacement along the line of action \[m\].
    pub mesh_disp: T,
    /// F_n: mesh force \[N\].
    pub mesh_force: T,
}

/// An angle θ − φ from (cos θ, sin θ) and (cos φ, sin φ): (cos(θ − φ), sin(θ − φ)).
/// A function rather than a closure, so it inlines into the SIMD kernels (closures do not
/// inherit their target features).
#[inline(always)]
fn rot<T: Real>(c: T, s: T, cp: T, sp: T) -> (T, T) {
    (c.mul_add(cp, s * sp), s.mul_add(cp, -(c * sp)))
}

/// The angular acceleration of the node a joint drives: (T_in − g'·T_out − J_ct·g'·g''·θ'²)
/// / (J_in + J·g'²), with J_ct = J times the Cardan velocity-term multiplier.
#[inline(always)]
fn joint_accel<T: Real>(
    torque_in: T,
    torque_out: T,
    j_ct: T,
    j: T,
    j_in: T,
    g: &CardanJoint<T>,
    w: T,
) -> T {
    let num = (-g.g1).mul_add(torque_out, torque_in);
    let num = (-(j_ct * g.g1 * g.g2 * w)).mul_add(w, num);
    num / (j * g.g1).mul_add(g.g1, j_in)
}

/// `force − c·v − k·x`: a force on a mass held by a spring `k` and a damper `c`.
#[inline(always)]
fn spring_damper<T: Real>(force: T, c: T, k: T, x: T, v: T) -> T {
    (-k).mul_add(x, (-c).mul_add(v, force))
}

/// The angles whose sines and cosines the right-hand side takes (docs/model.md §7f): the
/// three joints' input yokes θ1 + φ1, θ3 + φ2, θ5 + φ3, the mesh phase ψ = N1·θP, and the
/// motor ripple's phase n_e·Ω·t + φ_f \[rad\], at time `t` \[s\] and state `y`.
#[inline(always)]
pub fn phase_angles<T: Real>(d: &Derived<T>, t: T, y: &State<T>) -> [T; N_PHASES] {
    use idx::*;
    [
        y[THETA1] + d.phi1,
        y[THETA3] + d.phi2,
        y[THETA5] + d.phi3,
        d.n1 * y[THETA_P],
        d.fluct_omega.mul_add(t, d.fluct_phase),
    ]
}

impl<T: Real> Phases<T> {
    /// The phases of [`phase_angles`] at time `t` \[s\] and state `y`, by the sine and
    /// cosine kernel.
    #[inline(always)]
    pub fn of(d: &Derived<T>, t: T, y: &State<T>) -> Self {
        let mut phases = Self::blank();
        phases.fill(d, t, y);
        phases
    }

    /// Refills these phases in place as [`Phases::of`] `(d, t, y)`.
    #[inline(always)]
    pub fn fill(&mut self, d: &Derived<T>, t: T, y: &State<T>) {
        self.fill_angles(phase_angles(d, t, y));
    }
}

/// The right-hand side dy/dt = f(t, y) of docs/model.md §4–6 at time `t` \[s\].
#[inline(always)]
pub fn rhs<T: Real>(d: &Derived<T>, t: T, y: &State<T>, dy: &mut State<T>) -> Aux<T> {
    rhs_from(d, &Phases::of(d, t, y), t, y, dy)
}

/// [`rhs`] with the sines and cosines turned from `base` ([`Phases::at`]): an RK4 stage from
/// its step's [`Phases`]. With `base` of (t, y) itself, this is [`rhs`] bit for bit.
#[inline(always)]
pub fn rhs_from<T: Real>(
    d: &Derived<T>,
    base: &Phases<T>,
    t: T,
    y: &State<T>,
    dy: &mut State<T>,
) -> Aux<T> {
    use idx::*;
    let zero = T::splat(0.0);
    let one = T::splat(1.0);
    let angle = phase_angles(d, t, y);

    // Cardan joints.
    let [s1, s2, s3] = d.joint_shapes();
    let j1 = CardanJoint::eval_shaped(y[THETA1], &s1, base.at(0, angle[0]), true);
    let j2 = CardanJoint::eval_shaped(y[THETA3], &s2, base.at(1, angle[1]), true);
    let j3 = CardanJoint::eval_shaped(y[THETA5], &s3, base.at(2, angle[2]), false);
    let (w1, w3, w5, wp) = (
        y[THETA1 + N_DOF],
        y[THETA3 + N_DOF],
        y[THETA5 + N_DOF],
        y[THETA_P + N_DOF],
    );
    let (wg, wl, wr) = (y[THETA_G + N_DOF], y[THETA_L + N_DOF], y[THETA_R + N_DOF]);

    // Shaft torques (§3).
    let tau1 =
        d.k1.mul_add(j1.g - y[THETA3], d.c1 * j1.g1.mul_add(w1, -w3));
    let tau2 =
        d.k2.mul_add(j2.g - y[THETA5], d.c2 * j2.g1.mul_add(w3, -w5));
    let tau3 =
        d.k3.mul_add(j3.g - y[THETA_P], d.c3 * j3.g1.mul_add(w5, -wp));
    let tau_l = d.k4.mul_add(y[THETA_G] - y[THETA_L], d.c4 * (wg - wl));
    let tau_r = d.k5.mul_add(y[THETA_G] - y[THETA_R], d.c5 * (wg - wr));

    // Motor (§4): T0 + Ki·η + Kp·(Ω − θ1') + Ta·sin(n_e·Ω·t + φ_f).
    let governor = d.kp.mul_add(d.omega - w1, d.ki.mul_add(y[ETA], d.t0));
    let torque_m = d.ta.mul_add(base.at(4, angle[4]).0, governor);

    // Hypoid mesh (§5).
    let mut km = one;
    let mut te = zero;
    let mut dte = zero;
    let n_harm = d.n_ripple.max(d.n_te);
    if n_harm > 0 {
        let (s1, c1) = base.at(3, angle[3]);
        let (mut sn, mut cn) = (s1, c1);
        for i in 0..n_harm {
            if i > 0 {
                // cos/sin((i+1)ψ) by the angle-addition recurrence.
                let (s_next, c_next) = (sn.mul_add(c1, cn * s1), cn.mul_add(c1, -(sn * s1)));
                sn = s_next;
                cn = c_next;
            }
            if i < d.n_ripple {
                // cos(iψ + φ) = cos iψ·cos φ − sin iψ·sin φ
                let cos_arg = cn.mul_add(d.ripple_cos_phase[i], -(sn * d.ripple_sin_phase[i]));
                km = d.ripple_amp[i].mul_add(cos_arg, km);
            }
            if i < d.n_te {
                let cos_arg = cn.mul_add(d.te_cos_phase[i], -(sn * d.te_sin_phase[i]));
                let sin_arg = sn.mul_add(d.te_cos_phase[i], cn * d.te_sin_phase[i]);
                te = d.te_amp[i].mul_add(cos_arg, te);
                dte = (-(T::splat((i + 1) as f64) * d.te_amp[i])).mul_add(sin_arg, dte);
            }
        }
    }
    let km = d.km * km;
    let (dx, dy_, dz) = (y[XP] - y[XG], y[YP] - y[YG], y[ZP] - y[ZG]);
    let (dvx, dvy, dvz) = (
        y[XP + N_DOF] - y[XG + N_DOF],
        y[YP + N_DOF] - y[YG + N_DOF],
        y[ZP + N_DOF] - y[ZG + N_DOF],
    );
    // x_n = n·(rP − rG) + (λP·θP − λG·θG) − e, and its rate (e' = de/dψ·N1·θP'). The
    // rotations' terms are a difference of two rounded products, so that they cancel exactly
    // where the two products round alike (a rigid rotation).
    let along = d.nz.mul_add(dz, d.ny.mul_add(dy_, d.nx * dx));
    let twist = d.lambda_p * y[THETA_P] - d.lambda_g * y[THETA_G];
    let xn = (along + twist) - te;
    let along_rate = d.nz.mul_add(dvz, d.ny.mul_add(dvy, d.nx * dvx));
    let twist_rate = d.lambda_p * wp - d.lambda_g * wg;
    let xn_rate = (-(dte * d.n1)).mul_add(wp, along_rate + twist_rate);
    let b = d.half_backlash;
    let above = xn.gt(b);
    let below = xn.lt(-b);
    let f = T::select(above, xn - b, T::select(below, xn + b, zero));
    let in_contact = T::select(above, one, T::select(below, one, d.damping_in_backlash));
    let fn_ = km.mul_add(f, d.cm * in_contact * xn_rate);

    // Torsional accelerations (§4): (T_in − g'·T_out − J·g'·g''·θ'²) / (J_in + J·g'²).
    let ct = d.cardan_velocity_terms;
    dy[THETA1 + N_DOF] = joint_accel(torque_m, tau1, ct * d.j1, d.j1, d.j_fw, &j1, w1);
    dy[THETA3 + N_DOF] = joint_accel(tau1, tau2, ct * d.j3, d.j3, d.j2, &j2, w3);
    dy[THETA5 + N_DOF] = joint_accel(tau2, tau3, ct * d.j5, d.j5, d.j4, &j3, w5);
    dy[THETA_P + N_DOF] = (-d.lambda_p).mul_add(fn_, tau3) * d.inv_j6;
    dy[THETA_G + N_DOF] = d.lambda_g.mul_add(fn_, -(tau_l + tau_r)) * d.inv_j7;
    dy[THETA_L + N_DOF] = (tau_l - d.brake_torque) * d.inv_j8;
    dy[THETA_R + N_DOF] = (tau_r - d.brake_torque) * d.inv_j9;

    // Pinion and gear translations (Eq. 30, opposite forces): (±F_n·n − c·v − k·x)/m.
    let (fnx, fny, fnz) = (fn_ * d.nx, fn_ * d.ny, fn_ * d.nz);
    dy[XP + N_DOF] = spring_damper(-fnx, d.cpx, d.kpx, y[XP], y[XP + N_DOF]) * d.inv_mp;
    dy[YP + N_DOF] = spring_damper(-fny, d.cpy, d.kpy, y[YP], y[YP + N_DOF]) * d.inv_mp;
    dy[ZP + N_DOF] = spring_damper(-fnz, d.cpz, d.kpz, y[ZP], y[ZP + N_DOF]) * d.inv_mp;
    dy[XG + N_DOF] = spring_damper(fnx, d.cgx, d.kgx, y[XG], y[XG + N_DOF]) * d.inv_mg;
    dy[YG + N_DOF] = spring_damper(fny, d.cgy, d.kgy, y[YG], y[YG + N_DOF]) * d.inv_mg;
    dy[ZG + N_DOF] = spring_damper(fnz, d.cgz, d.kgz, y[ZG], y[ZG + N_DOF]) * d.inv_mg;

    // Intermediate support (§6): secondary couples of the joints, forces F = M/L.
    // M1o = T_1·cos x1·sin α1/sqrt(1 + sin²x1·tan²α1) = T_1·sin α1·cos(g1 + φ1), since
    // c²·(1 + s²·tan²α) = c²k² + s² = Q; likewise M2o with joint 2.
    let m1o = j1.g1 * tau1 * d.sin_a1 * j1.cos_out;
    let m2i = tau1 * j2.sin_in * d.tan_a2;
    let m2o = tau1 * d.sin_a2 * j2.cos_out;
    let m3i = tau2 * j3.sin_in * d.tan_a3;
    // Node angles without phases: θ2 = g1 (output yoke angle − φ1), θ3, θ4 = g2, θ5.
    let (cos2, sin2) = rot(j1.cos_out, j1.sin_out, d.cos_phi1, d.sin_phi1);
    let (cos3, sin3) = rot(j2.cos_in, j2.sin_in, d.cos_phi2, d.sin_phi2);
    let (cos4, sin4) = rot(j2.cos_out, j2.sin_out, d.cos_phi2, d.sin_phi2);
    let (cos5, sin5) = rot(j3.cos_in, j3.sin_in, d.cos_phi3, d.sin_phi3);
    let (f1, f2i, f2o, f3) = (
        m1o * d.inv_l1,
        m2i * d.inv_l2,
        m2o * d.inv_l2,
        m3i * d.inv_l3,
    );
    let fy = f1.mul_add(cos2, (-f2i).mul_add(cos3, f2o.mul_add(cos4, -(f3 * cos5))));
    let fz_rear = f2o.mul_add(sin4, -(f3 * sin5));
    let fz = f1.mul_add(sin2, (-f2i).mul_add(sin3, fz_rear * d.cos_a2));
    dy[YM + N_DOF] = spring_damper(fy, d.cy, d.ks, y[YM], y[YM + N_DOF]) * d.inv_mm;
    dy[ZM + N_DOF] = spring_damper(fz, d.cz, d.ks, y[ZM], y[ZM + N_DOF]) * d.inv_mm;

    // Kinematics and the governor integral.
    dy[..N_DOF].copy_from_slice(&y[N_DOF..2 * N_DOF]);
    dy[ETA] = d.omega - w1;

    Aux {
        mesh_disp: xn,
        mesh_force: fn_,
    }
}

/// Mean mesh stiffness factor and transmission error at mesh phase ψ, scalar (for the initial
/// condition and for tests): (k_m(ψ) [N/m], e(ψ) \[m\]).
pub fn mesh_at(d: &Derived<f64>, psi: f64) -> (f64, f64) {
    let mut k = 1.0;
    let mut e = 0.0;
    for i in 0..HARMONICS {
        let arg = (i + 1) as f64 * psi;
        let phase_k = d.ripple_sin_phase[i].atan2(d.ripple_cos_phase[i]);
        let phase_e = d.te_sin_phase[i].atan2(d.te_cos_phase[i]);
        k += d.ripple_amp[i] * (arg + phase_k).cos();
        e += d.te_amp[i] * (arg + phase_e).cos();
    }
    (d.km * k, e)
}

/// The derived constants of up to `V::LANES` sets in lanes, lane `l` holding set `l`, a short
/// list padded with copies of its last set (one set: every lane that set's).
#[inline(always)]
pub(crate) fn pack_sets<V: Lanes>(sets: &[Derived<f64>]) -> Derived<V> {
    let padded: Vec<Derived<f64>> = (0..V::LANES).map(|i| sets[i.min(sets.len() - 1)]).collect();
    Derived::pack(&padded, |values| {
        let mut v = V::splat(0.0);
        for (l, x) in values.enumerate() {
            v.set_lane(l, x);
        }
        v
    })
}

/// The rates of the rigid rotation at Ω \[rad/s\], by state value: Ω for the angles θ1, θ3,
/// θ5, θP, Ω·λP/λG for θG, θL, θR, zero elsewhere (indexed like the angles, not their rates).
pub fn rigid_rotation_rates(d: &Derived<f64>) -> State<f64> {
    use idx::*;
    let mut rate = [0.0; N_STATE];
    let gear_speed = d.omega * d.lambda_p / d.lambda_g;
    for i in [THETA1, THETA3, THETA5, THETA_P] {
        rate[i] = d.omega;
    }
    for i in [THETA_G, THETA_L, THETA_R] {
        rate[i] = gear_speed;
    }
    rate
}

/// The initial condition of docs/model.md §7: rigid rotation at Ω, shafts, bearings and mesh
/// preloaded for the mean torque, teeth on the driving flank.
pub fn initial_state(d: &Derived<f64>) -> State<f64> {
    use idx::*;
    let mut y = [0.0; N_STATE];
    let t0 = d.t0;
    y[THETA1] = 0.0;
    y[THETA3] = CardanJoint::eval(y[THETA1], d.cos_a1, d.phi1, false).g - t0 / d.k1;
    y[THETA5] = CardanJoint::eval(y[THETA3], d.cos_a2, d.phi2, false).g - t0 / d.k2;
    y[THETA_P] = CardanJoint::eval(y[THETA5], d.cos_a3, d.phi3, false).g - t0 / d.k3;
    let f0 = t0 / d.lambda_p;
    y[XP] = -f0 * d.nx / d.kpx;
    y[YP] = -f0 * d.ny / d.kpy;
    y[ZP] = -f0 * d.nz / d.kpz;
    y[XG] = f0 * d.nx / d.kgx;
    y[YG] = f0 * d.ny / d.kgy;
    y[ZG] = f0 * d.nz / d.kgz;
    let (km_psi, e) = mesh_at(d, d.n1 * y[THETA_P]);
    let target = t0.signum() * f64::from(t0 != 0.0) * d.half_backlash + f0 / km_psi;
    let translation = d.nx * (y[XP] - y[XG]) + d.ny * (y[YP] - y[YG]) + d.nz * (y[ZP] - y[ZG]);
    y[THETA_G] = (translation + d.lambda_p * y[THETA_P] - e - target) / d.lambda_g;
    y[THETA_L] = y[THETA_G] - d.brake_torque / d.k4;
    y[THETA_R] = y[THETA_G] - d.brake_torque / d.k5;
    let rate = rigid_rotation_rates(d);
    y[N_DOF..2 * N_DOF].copy_from_slice(&rate[..N_DOF]);
    y
}

/// Total mechanical energy \[J\] of the driveline (support excluded: it is driven one way):
/// kinetic energy of every node including θ2, θ4, θ6 through g'·θ', strain energy of shafts,
/// bearings and mesh (with the dead zone). For energy checks; ignores the motor, brakes and
/// governor, which do work on the system.
pub fn mechanical_energy(p: &Params, y: &State<f64>) -> f64 {
    use idx::*;
    let d = Derived::new(p);
    let j1 = CardanJoint::eval(y[THETA1], d.cos_a1, d.phi1, false);
    let j2 = CardanJoint::eval(y[THETA3], d.cos_a2, d.phi2, false);
    let j3 = CardanJoint::eval(y[THETA5], d.cos_a3, d.phi3, false);
    let v = |i: usize| y[i + N_DOF];
    let (w2, w4, w6) = (j1.g1 * v(THETA1), j2.g1 * v(THETA3), j3.g1 * v(THETA5));
    let sq = |x: f64| x * x;
    let kinetic = 0.5
        * (p.flywheel_inertia_kgm2 * sq(v(THETA1))
            + p.j1_kgm2 * sq(w2)
            + p.j2_kgm2 * sq(v(THETA3))
            + p.j3_kgm2 * sq(w4)
            + p.j4_kgm2 * sq(v(THETA5))
            + p.j5_kgm2 * sq(w6)
            + p.j6_kgm2 * sq(v(THETA_P))
            + p.j7_kgm2 * sq(v(THETA_G))
            + p.j8_kgm2 * sq(v(THETA_L))
            + p.j9_kgm2 * sq(v(THETA_R))
            + p.pinion_mass_kg * (sq(v(XP)) + sq(v(YP)) + sq(v(ZP)))
            + p.gear_mass_kg * (sq(v(XG)) + sq(v(YG)) + sq(v(ZG))));
    let (_, e) = mesh_at(&d, d.n1 * y[THETA_P]);
    let xn = d.nx * (y[XP] - y[XG])
        + d.ny * (y[YP] - y[YG])
        + d.nz * (y[ZP] - y[ZG])
        + d.lambda_p * y[THETA_P]
        - d.lambda_g * y[THETA_G]
        - e;
    let b = d.half_backlash;
    let f = if xn > b {
        xn - b
    } else if xn < -b {
        xn + b
    } else {
        0.0
    };
    let strain = 0.5
        * (d.k1 * sq(j1.g - y[THETA3])
            + d.k2 * sq(j2.g - y[THETA5])
            + d.k3 * sq(j3.g - y[THETA_P])
            + d.k4 * sq(y[THETA_G] - y[THETA_L])
            + d.k5 * sq(y[THETA_G] - y[THETA_R])
            + d.kpx * sq(y[XP])
            + d.kpy * sq(y[YP])
            + d.kpz * sq(y[ZP])
            + d.kgx * sq(y[XG])
            + d.kgy * sq(y[YG])
            + d.kgz * sq(y[ZG])
            + d.km * sq(f));
    kinetic + strain
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn joint(theta: f64, alpha_deg: f64, phi: f64) -> CardanJoint<f64> {
        CardanJoint::eval(theta, alpha_deg.to_radians().cos(), phi, true)
    }

    #[test]
    fn cardan_g_advances_by_pi_every_half_turn() {
        for alpha in [0.5, 5.0, 20.0, 29.0] {
            for k in 0..50 {
                let th = -7.0 + 0.37 * k as f64;
                let a = joint(th, alpha, 0.3).g;
                let b = joint(th + PI, alpha, 0.3).g;
                assert!((b - a - PI).abs() < 1e-12, "α={alpha} θ={th}: {}", b - a);
            }
        }
    }

    #[test]
    fn cardan_mean_velocity_ratio_is_one() {
        for alpha in [1.0, 10.0, 25.0] {
            let n = 20_000;
            let mean: f64 = (0..n)
                .map(|i| joint(2.0 * PI * i as f64 / n as f64, alpha, 0.0).g1)
                .sum::<f64>()
                / n as f64;
            assert!((mean - 1.0).abs() < 1e-12, "α={alpha}: {mean}");
        }
    }

    #[test]
    fn cardan_derivatives_match_finite_differences() {
        let h = 1e-5;
        for alpha in [3.0, 20.0] {
            for k in 0..40 {
                let th = 1000.0 + 0.41 * k as f64;
                let j = joint(th, alpha, 0.7);
                let dg = (joint(th + h, alpha, 0.7).g - joint(th - h, alpha, 0.7).g) / (2.0 * h);
                let d2g = (joint(th + h, alpha, 0.7).g1 - joint(th - h, alpha, 0.7).g1) / (2.0 * h);
                assert!((dg - j.g1).abs() < 1e-8, "g' {dg} vs {}", j.g1);
                assert!((d2g - j.g2).abs() < 1e-7, "g'' {d2g} vs {}", j.g2);
            }
        }
    }

    #[test]
    fn cardan_g_matches_arctan_form_modulo_pi() {
        for alpha in [0.5f64, 12.0, 29.5] {
            let c = alpha.to_radians().cos();
            for k in 0..200 {
                let th = -30.0 + 0.31 * k as f64;
                let phi = 0.2;
                let g = joint(th, alpha, phi).g;
                let reference = ((th + phi).tan() / c).atan() - phi;
                let r = (g - reference) / PI;
                assert!((r - r.round()).abs() < 1e-10, "α={alpha} θ={th}");
                // and the output yoke angle from the square-root identity
                let j = joint(th, alpha, phi);
                assert!(((g + phi).cos() - j.cos_out).abs() < 1e-12);
                assert!(((g + phi).sin() - j.sin_out).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn cardan_g_prime_equals_model_md_form() {
        // g' = 1/(A − B cos 2x), g'' = −2B sin 2x/(A − B cos 2x)², A, B of docs/model.md §2.
        let c = 17f64.to_radians().cos();
        let (a, b) = ((1.0 + c * c) / (2.0 * c), (1.0 - c * c) / (2.0 * c));
        for k in 0..100 {
            let x = 0.123 * k as f64;
            let j = CardanJoint::eval(x, c, 0.0, false);
            let den = a - b * (2.0 * x).cos();
            assert!((j.g1 - 1.0 / den).abs() < 1e-14);
            assert!((j.g2 + 2.0 * b * (2.0 * x).sin() / (den * den)).abs() < 1e-13);
        }
    }

    #[test]
    fn secondary_couple_identity_matches_model_md_form() {
        // M1o/T_1 = cos x·sin α/sqrt(1 + sin²x·tan²α) = sin α·cos(g + φ)
        let a: f64 = 13f64.to_radians();
        for k in 0..100 {
            let x = 0.2 * k as f64 - 3.0;
            let j = CardanJoint::eval(x, a.cos(), 0.0, true);
            let literal = x.cos() * a.sin() / (1.0 + x.sin().powi(2) * a.tan().powi(2)).sqrt();
            assert!((literal - a.sin() * j.cos_out).abs() < 1e-15);
        }
    }

    #[test]
    fn line_of_action_is_a_unit_vector_and_offset_leaves_lambda_p() {
        let mut p = Params::default();
        let m0 = MeshGeometry::new(&p);
        for e in [-40.0, 0.0, 20.0, 60.0, 100.0] {
            p.axis_offset_mm = e;
            let m = MeshGeometry::new(&p);
            let norm: f64 = m.n.iter().map(|x| x * x).sum();
            assert!((norm - 1.0).abs() < 1e-14);
            assert!((m.lambda_p - m0.lambda_p).abs() < 1e-15);
        }
        // At the reference offset β1 is Table 2's 47.97°.
        p.axis_offset_mm = 38.0;
        assert!((MeshGeometry::new(&p).beta1.to_degrees() - 47.97).abs() < 1e-12);
    }

    #[test]
    fn geometry_reproduces_table_1_stiffness() {
        // docs/model.md §6: D = 60, d = 54 mm, G = 80 GPa give 51,945 and 30,031 N·m/rad.
        let k1 = tube_stiffness(80e9, 0.060, 0.054, 0.6739);
        let k2 = tube_stiffness(80e9, 0.060, 0.054, 1.1656);
        assert!((k1 / 51945.0 - 1.0).abs() < 1e-3, "{k1}");
        assert!((k2 / 30031.0 - 1.0).abs() < 1e-3, "{k2}");
    }
}
