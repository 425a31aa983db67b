//! The joint-angle design rule: the second-order excitation of the three Cardan joints, checked
//! against the driveshaft industry's two limits (docs/model.md, "Joint-angle design rule").
//!
//! [`joint_check`] turns the joints' bend angles α1–α3, their phases φ1–φ3 and the shaft speed
//! into a [`JointCheck`]:
//!
//! - the **effective angle** θe of the whole chain, the single joint angle that would make the
//!   same second-order speed fluctuation as the three together: θe² = |±α1² ± α2² ± α3²|,
//!   joints with the same fork position taking the same sign (ELBE Gelenkwellen, *Technical
//!   information* §3.3, "Universal driveline with more than two joints",
//!   <http://www.elbe-group.de/technik/elbe_techan3_u.htm>). For phases that are not whole
//!   multiples of 90° the signed sum becomes the sum of phasors, θe² = |Σ α_j²·e^{2iφ_j}|,
//!   which is the same thing for 0°/90° phasing and what the model's kinematics give for any
//!   phasing (docs/model.md §2, tested below);
//! - the **torsional excitation** ω²·θe² \[rad/s²\]: the peak angular acceleration of the
//!   chain's output for a constant input speed ω;
//! - the **inertial excitation** ω²·α_j² \[rad/s²\] at each joint: the peak angular
//!   acceleration that joint alone imposes on the shaft member at its end, which no phasing of
//!   the other joints cancels.
//!
//! The limits, [`TORSIONAL_LIMIT_RAD_S2`] = 300 rad/s² and [`INERTIAL_LIMIT_RAD_S2`] =
//! 1000 rad/s², are those of Dana's Spicer Torsional Analysis Calculator
//! (<https://spicerparts.com/en-emear/calculators/torsional-analysis-calculator>: "Torsional
//! effects — Maximum 300 rad/sec/sec", "Inertia effects — Maximum 1000 rad/sec/sec", as its
//! results page is quoted in NZV8, 29 Oct 2018), the method of the Spicer Driveshaft
//! Application Guide DSAG-0200 (May 2022), "Driveline Analysis — Torsional and Inertial
//! Excitation".
//!
//! All three quantities are leading order in the angles (θ² for sin²θ/cos θ), as the guide's
//! rule is; at 3° the model's exact kinematics differ from them by 0.05 %.

use crate::params::Params;

/// Largest allowed torsional excitation (drive line angular acceleration) \[rad/s²\]: Spicer's
/// "Torsional effects — Maximum 300 rad/sec/sec".
pub const TORSIONAL_LIMIT_RAD_S2: f64 = 300.0;

/// Largest allowed inertial excitation at any joint \[rad/s²\]: Spicer's "Inertia effects —
/// Maximum 1000 rad/sec/sec".
pub const INERTIAL_LIMIT_RAD_S2: f64 = 1000.0;

/// Names of the joint-rule measures, in the order of [`JointCheck::measures`]; each carries
/// its unit, [`JOINT_MEASURE_UNITS`].
pub const JOINT_MEASURE_NAMES: [&str; 2] = [
    "joint_torsional_accel_rad_s2",
    "joint_inertial_accel_rad_s2",
];

/// Units of [`JOINT_MEASURE_NAMES`], as printed.
pub const JOINT_MEASURE_UNITS: [&str; 2] = ["rad/s²", "rad/s²"];

/// The joint-angle design rule evaluated for one parameter set (see the module overview).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCheck {
    /// Shaft speed ω, the input speed of joint 1 ([`checked_speed_rpm`]·2π/60: `speed_rpm`, or
    /// a run-up's highest speed) \[rad/s\].
    pub shaft_speed_rad_s: f64,
    /// Effective angle θe of the three joints together, sqrt|Σ α_j²·e^{2iφ_j}| \[°\].
    pub effective_angle_deg: f64,
    /// Torsional excitation ω²·θe², θe in rad: peak angular acceleration of the chain's
    /// output (the pinion) for a constant input speed \[rad/s²\].
    pub torsional_rad_s2: f64,
    /// Inertial excitation ω²·α_j² of joints 1, 2, 3, α in rad \[rad/s²\]. Joint 1 acts on the
    /// driving end of the intermediate shaft, joint 2 on its driven end and on the driving end
    /// of the main shaft, joint 3 on the driven end of the main shaft.
    pub inertial_per_joint_rad_s2: [f64; 3],
    /// Inertial excitation of the driveline: the largest of
    /// [`Self::inertial_per_joint_rad_s2`] \[rad/s²\].
    pub inertial_rad_s2: f64,
}

impl JointCheck {
    /// Whether the torsional excitation is within [`TORSIONAL_LIMIT_RAD_S2`] (limit included).
    pub fn torsional_ok(&self) -> bool {
        self.torsional_rad_s2 <= TORSIONAL_LIMIT_RAD_S2
    }

    /// Whether every joint's inertial excitation is within [`INERTIAL_LIMIT_RAD_S2`] (limit
    /// included).
    pub fn inertial_ok(&self) -> bool {
        self.inertial_rad_s2 <= INERTIAL_LIMIT_RAD_S2
    }

    /// The measures named by [`JOINT_MEASURE_NAMES`], in that order \[rad/s², rad/s²\].
    pub fn measures(&self) -> [f64; 2] {
        [self.torsional_rad_s2, self.inertial_rad_s2]
    }
}

/// The shaft speed the joint-angle rule is checked at \[rpm\]: `speed_rpm`, or for a run-up
/// (`runup_rate_rpm_per_s` > 0, which ignores `speed_rpm`) the highest speed it reaches, the
/// larger of `runup_start_rpm` and `runup_end_rpm`: the excitations grow with ω².
pub fn checked_speed_rpm(p: &Params) -> f64 {
    if p.runup_rate_rpm_per_s > 0.0 {
        p.runup_start_rpm.max(p.runup_end_rpm)
    } else {
        p.speed_rpm
    }
}

/// Evaluates the joint-angle design rule for `p`: joint angles `alpha1_deg`–`alpha3_deg`,
/// phases `joint1_phase_deg`–`joint3_phase_deg`, at the shaft speed [`checked_speed_rpm`]
/// (`speed_rpm`, or a run-up's highest speed).
pub fn joint_check(p: &Params) -> JointCheck {
    let omega = checked_speed_rpm(p) * std::f64::consts::TAU / 60.0;
    let alpha = [p.alpha1_deg, p.alpha2_deg, p.alpha3_deg].map(f64::to_radians);
    let phi = [p.joint1_phase_deg, p.joint2_phase_deg, p.joint3_phase_deg].map(f64::to_radians);
    // Joint j adds (α_j²/2)·cos 2(θ + φ_j) to the chain's velocity ratio (docs/model.md §2,
    // g' to second order in α): the chain's fluctuation is the phasor sum of the α_j²·e^{2iφ_j}.
    let (re, im) = alpha.iter().zip(&phi).fold((0.0, 0.0), |(re, im), (a, f)| {
        (re + a * a * (2.0 * f).cos(), im + a * a * (2.0 * f).sin())
    });
    let effective_sq = re.hypot(im);
    let w2 = omega * omega;
    let inertial_per_joint_rad_s2 = alpha.map(|a| w2 * a * a);
    JointCheck {
        shaft_speed_rad_s: omega,
        effective_angle_deg: effective_sq.sqrt().to_degrees(),
        torsional_rad_s2: w2 * effective_sq,
        inertial_per_joint_rad_s2,
        inertial_rad_s2: inertial_per_joint_rad_s2.into_iter().fold(0.0, f64::max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driveline::CardanJoint;
    use std::f64::consts::{PI, TAU};

    fn params(alpha_deg: [f64; 3], phase_deg: [f64; 3], rpm: f64) -> Params {
        let mut p = Params::default();
        p.alpha1_deg = alpha_deg[0];
        p.alpha2_deg = alpha_deg[1];
        p.alpha3_deg = alpha_deg[2];
        p.joint1_phase_deg = phase_deg[0];
        p.joint2_phase_deg = phase_deg[1];
        p.joint3_phase_deg = phase_deg[2];
        p.speed_rpm = rpm;
        p
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    #[test]
    fn single_angle_gives_omega_squared_theta_squared() {
        // 3000 rpm = 100π rad/s; 6° = π/30 rad: ω²θ² = (100π·π/30)² = 1082.3 rad/s².
        let c = joint_check(&params([6.0, 0.0, 0.0], [0.0; 3], 3000.0));
        let expected = (100.0 * PI * PI / 30.0).powi(2);
        assert!((expected - 1082.3).abs() < 0.05, "{expected}");
        assert!(close(c.shaft_speed_rad_s, 100.0 * PI, 1e-15));
        assert!(
            close(c.effective_angle_deg, 6.0, 1e-14),
            "{}",
            c.effective_angle_deg
        );
        assert!(
            close(c.torsional_rad_s2, expected, 1e-14),
            "{}",
            c.torsional_rad_s2
        );
        assert!(close(c.inertial_rad_s2, expected, 1e-14));
        assert_eq!(c.inertial_per_joint_rad_s2[1], 0.0);
        assert_eq!(c.inertial_per_joint_rad_s2[2], 0.0);
        assert!(!c.torsional_ok() && !c.inertial_ok());
        // 2° at the same speed: 120.3 rad/s², within both limits.
        let small = joint_check(&params([2.0, 0.0, 0.0], [0.0; 3], 3000.0));
        assert!((small.torsional_rad_s2 - 120.26).abs() < 0.01);
        assert!(small.torsional_ok() && small.inertial_ok());
        assert_eq!(c.measures(), [c.torsional_rad_s2, c.inertial_rad_s2]);
    }

    #[test]
    fn defaults_are_far_inside_both_limits() {
        // α = 0.5°, 0.1°, 0.5°, all phases 0 (same sign): θe² = 0.51 deg², ω = 50π rad/s.
        let c = joint_check(&Params::default());
        let deg2 = (PI / 180.0).powi(2);
        let w2 = (50.0 * PI).powi(2);
        assert!(close(c.effective_angle_deg, 0.51f64.sqrt(), 1e-14));
        assert!(close(c.torsional_rad_s2, w2 * 0.51 * deg2, 1e-14));
        assert!(close(c.inertial_rad_s2, w2 * 0.25 * deg2, 1e-14));
        assert!(c.torsional_ok() && c.inertial_ok());
    }

    #[test]
    fn equal_angles_phased_90_degrees_apart_cancel() {
        // Two equal joints of opposite sign (fork positions 90° apart) cancel; the inertial
        // excitation of each joint stays.
        let c = joint_check(&params([3.0, 3.0, 0.0], [0.0, 90.0, 0.0], 2500.0));
        let one = joint_check(&params([3.0, 0.0, 0.0], [0.0; 3], 2500.0));
        assert!(c.torsional_rad_s2 < 1e-12 * one.torsional_rad_s2, "{c:?}");
        assert!(c.effective_angle_deg < 1e-6);
        assert!(close(c.inertial_rad_s2, one.torsional_rad_s2, 1e-14));
        // In phase they add: θe² = 2α².
        let same = joint_check(&params([3.0, 3.0, 0.0], [0.0; 3], 2500.0));
        assert!(close(
            same.torsional_rad_s2,
            2.0 * one.torsional_rad_s2,
            1e-14
        ));
        // The ± rule of the guide: +α1² − α2² + α3² for phases 0°, 90°, 180°.
        let signed = joint_check(&params([2.0, 3.0, 4.0], [0.0, 90.0, 180.0], 1000.0));
        let expected_deg = (4.0f64 - 9.0 + 16.0).sqrt();
        assert!(close(signed.effective_angle_deg, expected_deg, 1e-12));
        // A phase of −90° or 270° is the same fork position as 90°.
        for f in [-90.0, 270.0] {
            let c = joint_check(&params([2.0, 3.0, 4.0], [0.0, f, 180.0], 1000.0));
            assert!(close(c.effective_angle_deg, expected_deg, 1e-12));
        }
    }

    #[test]
    fn excitations_scale_exactly_with_speed_squared() {
        let p = params([1.3, 0.7, 2.1], [10.0, 75.0, -30.0], 1000.0);
        let base = joint_check(&p);
        for k in [0.5, 2.0, 3.7] {
            let mut q = p;
            q.speed_rpm = 1000.0 * k;
            let c = joint_check(&q);
            assert!(close(
                c.torsional_rad_s2,
                k * k * base.torsional_rad_s2,
                1e-14
            ));
            assert!(close(
                c.inertial_rad_s2,
                k * k * base.inertial_rad_s2,
                1e-14
            ));
            assert_eq!(c.effective_angle_deg, base.effective_angle_deg);
        }
        assert_eq!(
            joint_check(&params([3.0; 3], [0.0; 3], 0.0)).torsional_rad_s2,
            0.0
        );
    }

    #[test]
    fn a_runup_is_checked_at_the_highest_speed_it_reaches() {
        // One joint at 6°: ω²·θ² = 270.6 rad/s² at 1500 rpm (passes the 300 rad/s² limit),
        // 481.0 rad/s² at 2000 rpm (fails). A run-up 1500 → 2000 rpm ignores speed_rpm (here
        // 1000 rpm, where it would pass with 120 rad/s²) and must fail at its end speed.
        let angle = (6.0f64).to_radians();
        let at = |rpm: f64| (rpm * TAU / 60.0).powi(2) * angle * angle;
        assert!(at(1500.0) < TORSIONAL_LIMIT_RAD_S2 && at(2000.0) > TORSIONAL_LIMIT_RAD_S2);
        let start = joint_check(&params([6.0, 0.0, 0.0], [0.0; 3], 1500.0));
        assert!(start.torsional_ok(), "{start:?}");
        let mut runup = params([6.0, 0.0, 0.0], [0.0; 3], 1000.0);
        runup.runup_start_rpm = 1500.0;
        runup.runup_end_rpm = 2000.0;
        runup.runup_rate_rpm_per_s = 250.0;
        assert_eq!(checked_speed_rpm(&runup), 2000.0);
        let c = joint_check(&runup);
        assert!(close(c.torsional_rad_s2, at(2000.0), 1e-14), "{c:?}");
        assert!(close(c.shaft_speed_rad_s, 2000.0 * TAU / 60.0, 1e-15));
        assert!(!c.torsional_ok(), "{c:?}");
        // no run-up: the rule is that of speed_rpm, whatever the run-up's speeds say
        runup.runup_rate_rpm_per_s = 0.0;
        assert_eq!(checked_speed_rpm(&runup), 1000.0);
        assert!(joint_check(&runup).torsional_ok());
    }

    /// Peak over one revolution of |d²θ_out/dθ²|·ω² for the chain joint 1 → joint 2 →
    /// joint 3 of the model (`CardanJoint::eval`), driven at constant ω: the output's angular
    /// acceleration amplitude \[rad/s²\].
    fn model_peak_accel(alpha_deg: [f64; 3], phase_deg: [f64; 3], omega: f64) -> f64 {
        let c = alpha_deg.map(|a| a.to_radians().cos());
        let f = phase_deg.map(f64::to_radians);
        let n = 20_000;
        (0..n)
            .map(|i| {
                let th = TAU * i as f64 / n as f64;
                let j1 = CardanJoint::eval(th, c[0], f[0], false);
                let j2 = CardanJoint::eval(j1.g, c[1], f[1], false);
                let j3 = CardanJoint::eval(j2.g, c[2], f[2], false);
                // Chain rule for g3(g2(g1(θ))): the second derivative.
                let d1 = j2.g1 * j1.g1;
                let d2 = j2.g2 * j1.g1 * j1.g1 + j2.g1 * j1.g2;
                (j3.g2 * d1 * d1 + j3.g1 * d2).abs() * omega * omega
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn single_joint_rule_matches_the_model_kinematics_at_3_degrees() {
        let omega = 1500.0 * TAU / 60.0;
        let model = model_peak_accel([3.0, 0.0, 0.0], [0.0; 3], omega);
        let rule = joint_check(&params([3.0, 0.0, 0.0], [0.0; 3], 1500.0)).torsional_rad_s2;
        assert!(close(model, rule, 0.01), "model {model} rule {rule}");
        // Whatever the joint's own phase.
        let model = model_peak_accel([3.0, 0.0, 0.0], [37.0, 0.0, 0.0], omega);
        assert!(close(model, rule, 0.01), "model {model} rule {rule}");
    }

    #[test]
    fn phasor_rule_matches_the_model_kinematics_for_three_joints() {
        let omega = 2000.0 * TAU / 60.0;
        for (alpha, phase) in [
            ([3.0, 1.0, 2.0], [0.0, 0.0, 0.0]),
            ([3.0, 1.0, 2.0], [0.0, 90.0, 0.0]),
            ([2.0, 3.0, 2.5], [0.0, 90.0, 180.0]),
            ([2.0, 3.0, 2.5], [20.0, -65.0, 140.0]),
        ] {
            let model = model_peak_accel(alpha, phase, omega);
            let rule = joint_check(&params(alpha, phase, 2000.0)).torsional_rad_s2;
            assert!(
                close(model, rule, 0.02),
                "{alpha:?} {phase:?}: model {model} rule {rule}"
            );
        }
        // Two equal joints phased to cancel: the model's residue is fourth order in α,
        // two orders below one joint's excitation.
        let cancelled = model_peak_accel([3.0, 3.0, 0.0], [0.0, 90.0, 0.0], omega);
        let one = model_peak_accel([3.0, 0.0, 0.0], [0.0; 3], omega);
        assert!(cancelled < 0.01 * one, "{cancelled} vs {one}");
    }
}
