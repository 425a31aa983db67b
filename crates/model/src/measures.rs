//! The response measures of docs/model.md section 10, accumulated on the fly over the measurement
//! window, written over [`Real`] so a lane vector of parameter sets accumulates in one pass.

use crate::driveline::{idx, Aux, Derived, State, N_DOF};
use crate::real::Real;

/// Names of the response measures, in output order (every one but `status` is a float).
pub const MEASURE_NAMES: [&str; 12] = [
    "reducer_torsion_deg",
    "reducer_planar_m",
    "gear_planar_m",
    "support_accel_y_peak_ms2",
    "support_accel_z_peak_ms2",
    "support_accel_rms_ms2",
    "mesh_force_mean_n",
    "mesh_force_amp_n",
    "dte_rms_m",
    "contact_loss_frac",
    "backside_contact_frac",
    "pinion_speed_fluct_rpm",
];

/// Units of [`MEASURE_NAMES`], in the same order.
pub const MEASURE_UNITS: [&str; 12] = [
    "°", "m", "m", "m/s²", "m/s²", "m/s²", "N", "N", "m", "-", "-", "rpm",
];

/// Outcome of one simulation (docs/model.md §7c).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Periodic mode: a verified steady state — every state and every measure finite, the
    /// response within the plausibility limits ([`Plausibility`]), and the orbit (of
    /// `period_multiple` shaft periods) reached within its `steady_error`.
    Ok,
    /// Periodic mode: a periodic orbit (of `period_multiple` shaft periods) reached within
    /// its `steady_error`, but unstable: a Floquet multiplier lies outside the unit circle
    /// (docs/model.md §7d), so a rig would leave it for another motion. The measures are
    /// the orbit's.
    Unstable,
    /// Periodic mode: no steady state, and no other motion decided, within
    /// `max_settle_periods`; the measures are those of the last window.
    NotSettled,
    /// Periodic mode: the motion settles onto an invariant torus (an invariant closed curve
    /// of the Poincaré map, docs/model.md §7c): bounded, regular, never repeating. The
    /// measures are those of the last window.
    QuasiPeriodic,
    /// Periodic mode: the motion is chaotic by the 0-1 test on its Poincaré samples
    /// (docs/model.md §7c). The measures are those of the last window.
    Chaotic,
    /// Fixed mode or a run-up: a time history of fixed length, not a steady state; the
    /// measures describe its window (docs/model.md §7a).
    Transient,
    /// A state or a measure became non-finite, or a state left the range the model is
    /// evaluated in ([`crate::rk4::state_is_sound`]); the measures are not defined.
    Diverged,
    /// Every measure finite, but the response exceeds the model's own scales
    /// ([`Plausibility`], docs/model.md §10b): the equations no longer describe a driveline.
    /// The measures are still reported. Only a steady state (`Ok`) or a transient is
    /// relabelled so; a motion that did not settle keeps its own label.
    Implausible,
}

impl Status {
    /// `"ok"`, `"unstable"`, `"not_settled"`, `"quasi_periodic"`, `"chaotic"`, `"transient"`,
    /// `"diverged"` or `"implausible"`, as written in output.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Unstable => "unstable",
            Status::NotSettled => "not_settled",
            Status::QuasiPeriodic => "quasi_periodic",
            Status::Chaotic => "chaotic",
            Status::Transient => "transient",
            Status::Diverged => "diverged",
            Status::Implausible => "implausible",
        }
    }
}

/// Fraction of the pinion mean radius R1 that bounds every translation amplitude, the
/// dynamic transmission error and the mesh deflection F_n/k_m (docs/model.md §10b) \[-\].
pub const LENGTH_LIMIT_OF_R1: f64 = 0.1;

/// Bound on the pinion's speed fluctuation (half peak-to-peak of θP') as a fraction of the
/// commanded speed Ω: beyond it the pinion would turn backwards \[-\].
pub const SPEED_FLUCT_LIMIT_OF_OMEGA: f64 = 1.0;

/// Speed scale used instead of Ω below it (a driveline held at or near rest, fixed mode only)
/// \[rad/s\]: 2π rad/s, 60 rpm.
pub const SPEED_FLOOR_RAD_S: f64 = std::f64::consts::TAU;

/// The physical-plausibility rule of docs/model.md §10b, against the model's own scales.
///
/// A response is implausible when any ratio of [`Plausibility::ratios`] exceeds 1:
///
/// - **length**: max(reducer_planar_m, gear_planar_m, dte_rms_m) against
///   [`LENGTH_LIMIT_OF_R1`]·R1 (1.9 mm at the defaults; real designs reach about 1e-6 m);
/// - **mesh deflection**: max(|mesh_force_mean_n|, mesh_force_amp_n)/k_m against the same
///   length: teeth deflected that far along the line of action no longer mesh as Eq. 24–29
///   assume;
/// - **speed**: pinion_speed_fluct_rpm against [`SPEED_FLUCT_LIMIT_OF_OMEGA`]·Ω (Ω at least
///   [`SPEED_FLOOR_RAD_S`]; a run-up's end speed): the pinion must not turn backwards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausibility {
    /// Largest plausible translation amplitude, DTE and mesh deflection \[m\].
    pub length_m: f64,
    /// Mean mesh stiffness k_m \[N/m\].
    pub mesh_stiffness_n_per_m: f64,
    /// Largest plausible pinion speed fluctuation \[rpm\].
    pub speed_fluct_rpm: f64,
}

/// Names of the ratios of [`Plausibility::ratios`], in order.
pub const PLAUSIBILITY_NAMES: [&str; 3] = ["length", "mesh_deflection", "speed"];

impl Plausibility {
    /// The limits of one parameter set.
    pub fn of(d: &Derived<f64>) -> Self {
        Self {
            length_m: LENGTH_LIMIT_OF_R1 * d.r1,
            mesh_stiffness_n_per_m: d.km,
            speed_fluct_rpm: SPEED_FLUCT_LIMIT_OF_OMEGA * d.omega_max.max(SPEED_FLOOR_RAD_S) * 60.0
                / std::f64::consts::TAU,
        }
    }

    /// Each measured quantity over its limit, in the order of [`PLAUSIBILITY_NAMES`] \[-\];
    /// the response is plausible when every ratio is at most 1.
    pub fn ratios(&self, m: &Measures) -> [f64; 3] {
        let length = m.reducer_planar_m.max(m.gear_planar_m).max(m.dte_rms_m);
        let force = m.mesh_force_mean_n.abs().max(m.mesh_force_amp_n);
        [
            length / self.length_m,
            force / self.mesh_stiffness_n_per_m / self.length_m,
            m.pinion_speed_fluct_rpm / self.speed_fluct_rpm,
        ]
    }

    /// Whether every ratio is at most 1.
    pub fn holds(&self, m: &Measures) -> bool {
        self.ratios(m).iter().all(|r| *r <= 1.0)
    }
}

/// The status and measures a point reports, from the status its integration ended with and
/// the measures of its window — the one rule of both the scalar and the batch paths:
/// a non-finite measure makes the point `Diverged` (no measures); an `Ok` or `Transient`
/// point whose measures break [`Plausibility`] becomes `Implausible` (measures kept); a
/// motion that did not settle (`NotSettled`, `QuasiPeriodic`, `Chaotic`) keeps its label.
pub fn classify(
    d: &Derived<f64>,
    status: Status,
    measures: Measures,
) -> (Status, Option<Measures>) {
    if status == Status::Diverged || !measures.to_array().iter().all(|v| v.is_finite()) {
        return (Status::Diverged, None);
    }
    if matches!(status, Status::Ok | Status::Transient) && !Plausibility::of(d).holds(&measures) {
        return (Status::Implausible, Some(measures));
    }
    (status, Some(measures))
}

/// The section-10 response measures of one simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measures {
    /// Half peak-to-peak of θP − Ω·t [°].
    pub reducer_torsion_deg: f64,
    /// sqrt(A_y² + A_z²) of the pinion translations yP, zP, A = half peak-to-peak \[m\].
    pub reducer_planar_m: f64,
    /// The same for the gear, yG, zG \[m\].
    pub gear_planar_m: f64,
    /// max |ym''| [m/s²].
    pub support_accel_y_peak_ms2: f64,
    /// max |zm''| [m/s²].
    pub support_accel_z_peak_ms2: f64,
    /// sqrt(mean(ym''² + zm''²)) [m/s²].
    pub support_accel_rms_ms2: f64,
    /// Mean of F_n \[N\].
    pub mesh_force_mean_n: f64,
    /// Half peak-to-peak of F_n \[N\].
    pub mesh_force_amp_n: f64,
    /// RMS of x_n about its mean (dynamic transmission error) \[m\].
    pub dte_rms_m: f64,
    /// Fraction of samples with |x_n| ≤ b (teeth apart) [-].
    pub contact_loss_frac: f64,
    /// Fraction of samples with x_n < −b (back-flank contact) [-].
    pub backside_contact_frac: f64,
    /// Half peak-to-peak of θP' \[rpm\].
    pub pinion_speed_fluct_rpm: f64,
}

impl Measures {
    /// The measures in the order of [`MEASURE_NAMES`].
    pub fn to_array(&self) -> [f64; 12] {
        [
            self.reducer_torsion_deg,
            self.reducer_planar_m,
            self.gear_planar_m,
            self.support_accel_y_peak_ms2,
            self.support_accel_z_peak_ms2,
            self.support_accel_rms_ms2,
            self.mesh_force_mean_n,
            self.mesh_force_amp_n,
            self.dte_rms_m,
            self.contact_loss_frac,
            self.backside_contact_frac,
            self.pinion_speed_fluct_rpm,
        ]
    }

    /// The measure called `name`, if there is one.
    pub fn get(&self, name: &str) -> Option<f64> {
        MEASURE_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| self.to_array()[i])
    }
}

/// A running minimum and maximum.
#[derive(Debug, Clone, Copy)]
struct Range<T> {
    min: T,
    max: T,
}

impl<T: Real> Range<T> {
    fn new() -> Self {
        Self {
            min: T::splat(f64::INFINITY),
            max: T::splat(f64::NEG_INFINITY),
        }
    }
    #[inline(always)]
    fn add(&mut self, x: T) {
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }
    fn half_span(&self) -> T {
        (self.max - self.min) * T::splat(0.5)
    }
}

/// Accumulates the measures over the window's samples, one sample per RK4 step.
///
/// x_n's variance is accumulated about its first sample, so that the small dynamic part is not
/// lost against the static deflection and the backlash.
#[derive(Debug, Clone, Copy)]
pub struct MeasureAccumulator<T> {
    torsion: Range<T>,
    yp: Range<T>,
    zp: Range<T>,
    yg: Range<T>,
    zg: Range<T>,
    force: Range<T>,
    pinion_speed: Range<T>,
    accel_y_peak: T,
    accel_z_peak: T,
    accel_sq_sum: T,
    force_sum: T,
    disp_ref: T,
    disp_sum: T,
    disp_sq_sum: T,
    gap_count: T,
    backside_count: T,
    /// Samples added, per lane (lanes of a batch start their windows at different steps).
    samples: T,
}

impl<T: Real> Default for MeasureAccumulator<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> MeasureAccumulator<T> {
    /// An empty accumulator.
    pub fn new() -> Self {
        let zero = T::splat(0.0);
        Self {
            torsion: Range::new(),
            yp: Range::new(),
            zp: Range::new(),
            yg: Range::new(),
            zg: Range::new(),
            force: Range::new(),
            pinion_speed: Range::new(),
            accel_y_peak: zero,
            accel_z_peak: zero,
            accel_sq_sum: zero,
            force_sum: zero,
            disp_ref: zero,
            disp_sum: zero,
            disp_sq_sum: zero,
            gap_count: zero,
            backside_count: zero,
            samples: zero,
        }
    }

    /// Starts the lanes outside `keep` afresh (an empty window), leaving the lanes in `keep`.
    #[inline(always)]
    pub fn reset_lanes(&mut self, keep: T::Mask) {
        let fresh = Self::new();
        let pick = |a: T, b: T| T::select(keep, a, b);
        let range = |a: Range<T>, b: Range<T>| Range {
            min: pick(a.min, b.min),
            max: pick(a.max, b.max),
        };
        *self = Self {
            torsion: range(self.torsion, fresh.torsion),
            yp: range(self.yp, fresh.yp),
            zp: range(self.zp, fresh.zp),
            yg: range(self.yg, fresh.yg),
            zg: range(self.zg, fresh.zg),
            force: range(self.force, fresh.force),
            pinion_speed: range(self.pinion_speed, fresh.pinion_speed),
            accel_y_peak: pick(self.accel_y_peak, fresh.accel_y_peak),
            accel_z_peak: pick(self.accel_z_peak, fresh.accel_z_peak),
            accel_sq_sum: pick(self.accel_sq_sum, fresh.accel_sq_sum),
            force_sum: pick(self.force_sum, fresh.force_sum),
            disp_ref: pick(self.disp_ref, fresh.disp_ref),
            disp_sum: pick(self.disp_sum, fresh.disp_sum),
            disp_sq_sum: pick(self.disp_sq_sum, fresh.disp_sq_sum),
            gap_count: pick(self.gap_count, fresh.gap_count),
            backside_count: pick(self.backside_count, fresh.backside_count),
            samples: pick(self.samples, fresh.samples),
        };
    }

    /// Adds the sample at time `t` \[s\] of a run at the constant speed `omega` Ω \[rad/s\]:
    /// state `y`, its derivative `dy` and the mesh quantities `aux`, all from the right-hand
    /// side at (t, y); `half_backlash` is b \[m\]. The torsion is measured about the uniform
    /// rotation Ω·t and the speed fluctuation is that of θP' itself (its half peak-to-peak is
    /// that of θP' − Ω): [`Self::add_about`] with the reference angle Ω·t and speed 0.
    #[inline(always)]
    pub fn add(
        &mut self,
        t: T,
        y: &State<T>,
        dy: &State<T>,
        aux: &Aux<T>,
        omega: T,
        half_backlash: T,
    ) {
        // θP' − 0 is θP' bitwise: the constant-speed measures are those of before
        self.add_about(omega * t, T::splat(0.0), y, dy, aux, half_backlash);
    }

    /// Adds a sample measured about a reference rotation (docs/model.md §10): the torsion is
    /// θP − `angle_ref` \[rad\] and the speed fluctuation θP' − `speed_ref` \[rad/s\], the
    /// reference's angle and speed at the sample's time (a run-up's ramp, say); `y`, `dy`,
    /// `aux` and `half_backlash` b \[m\] as for [`Self::add`].
    #[inline(always)]
    pub fn add_about(
        &mut self,
        angle_ref: T,
        speed_ref: T,
        y: &State<T>,
        dy: &State<T>,
        aux: &Aux<T>,
        half_backlash: T,
    ) {
        use idx::*;
        let one = T::splat(1.0);
        let zero = T::splat(0.0);
        self.torsion.add(y[THETA_P] - angle_ref);
        self.yp.add(y[YP]);
        self.zp.add(y[ZP]);
        self.yg.add(y[YG]);
        self.zg.add(y[ZG]);
        self.force.add(aux.mesh_force);
        self.pinion_speed.add(y[THETA_P + N_DOF] - speed_ref);
        let (ay, az) = (dy[YM + N_DOF], dy[ZM + N_DOF]);
        self.accel_y_peak = self.accel_y_peak.max(ay.abs());
        self.accel_z_peak = self.accel_z_peak.max(az.abs());
        self.accel_sq_sum += ay * ay + az * az;
        self.force_sum += aux.mesh_force;
        self.disp_ref = T::select(self.samples.le(zero), aux.mesh_disp, self.disp_ref);
        let dx = aux.mesh_disp - self.disp_ref;
        self.disp_sum += dx;
        self.disp_sq_sum += dx * dx;
        let xn = aux.mesh_disp;
        self.gap_count += T::select(xn.abs().le(half_backlash), one, zero);
        self.backside_count += T::select(xn.lt(-half_backlash), one, zero);
        self.samples += one;
    }

    /// Number of samples added (per lane).
    pub fn samples(&self) -> T {
        self.samples
    }

    /// The measures, lane by lane: `lane(v)` turns each accumulated quantity into `f64` for
    /// the lane wanted (the identity for scalars).
    pub fn finish_with(&self, lane: impl Fn(T) -> f64) -> Measures {
        let n = lane(self.samples).max(1.0);
        let h = |r: &Range<T>| lane(r.half_span());
        let mean_dx = lane(self.disp_sum) / n;
        let var = (lane(self.disp_sq_sum) / n - mean_dx * mean_dx).max(0.0);
        Measures {
            reducer_torsion_deg: h(&self.torsion).to_degrees(),
            reducer_planar_m: h(&self.yp).hypot(h(&self.zp)),
            gear_planar_m: h(&self.yg).hypot(h(&self.zg)),
            support_accel_y_peak_ms2: lane(self.accel_y_peak),
            support_accel_z_peak_ms2: lane(self.accel_z_peak),
            support_accel_rms_ms2: (lane(self.accel_sq_sum) / n).sqrt(),
            mesh_force_mean_n: lane(self.force_sum) / n,
            mesh_force_amp_n: h(&self.force),
            dte_rms_m: var.sqrt(),
            contact_loss_frac: lane(self.gap_count) / n,
            backside_contact_frac: lane(self.backside_count) / n,
            pinion_speed_fluct_rpm: h(&self.pinion_speed) * 60.0 / std::f64::consts::TAU,
        }
    }
}

impl MeasureAccumulator<f64> {
    /// The measures of a scalar run.
    pub fn finish(&self) -> Measures {
        self.finish_with(|v| v)
    }
}
