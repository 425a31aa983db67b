//! Every quantity of the model, by canonical name.
//!
//! [`Params`] holds one parameter set: one `f64` per named quantity, in the unit its name
//! carries (`_mm`, `_deg`, `_rpm`, `_um`, …; SI otherwise). [`PARAMS`] describes each one —
//! unit, default, allowed range, source — and gets or sets it by name, so any quantity can be
//! swept. Flags are stored as 0 or 1, tooth counts as whole numbers, and the one optional
//! quantity (`shaft_damping_ratio`) as NaN when it is not given.
//!
//! Every range but a flag's is finite at both ends, wide around any real design, so that no
//! product of the equations or of the modal analysis can overflow (docs/model.md §9).

use crate::error::ModelError;

/// How a parameter's `f64` is to be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A real number in the stated unit.
    Real,
    /// A whole number (stored as `f64`).
    Integer,
    /// A switch: 0 = off, 1 = on.
    Flag,
    /// A real number that may be absent (stored as NaN); absence selects another source.
    Optional,
}

/// One end of an allowed range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The limit, in the parameter's unit.
    pub value: f64,
    /// Whether the limit itself is allowed.
    pub inclusive: bool,
}

const fn ge(value: f64) -> Bound {
    Bound {
        value,
        inclusive: true,
    }
}
const fn gt(value: f64) -> Bound {
    Bound {
        value,
        inclusive: false,
    }
}
const fn lt(value: f64) -> Bound {
    Bound {
        value,
        inclusive: false,
    }
}
const fn le(value: f64) -> Bound {
    Bound {
        value,
        inclusive: true,
    }
}
const ANY_LO: Bound = gt(f64::NEG_INFINITY);
const ANY_HI: Bound = lt(f64::INFINITY);
/// Phases are angles: given within one turn either way, [−360, 360] °, so that the phase added
/// to a shaft angle never leaves the range where the batch's `sin`/`cos` match libm.
const PHASE_LO: Bound = ge(-360.0);
const PHASE_HI: Bound = le(360.0);
/// Shortest joint-to-support lever L1 = l1 − s or L2 = s of Eq. 7 \[mm\]: the support's bearing
/// and the joint's cross are each wider than this, and the forces F = M/L stay finite.
pub const MIN_LEVER_MM: f64 = 1.0;
/// Upper limit of the period counts (so step counts cannot overflow).
const MAX_PERIODS: Bound = Bound {
    value: 1.0e7,
    inclusive: true,
};

/// Most RK4 steps one point may cost \[-\]: the fixed mode's (settle_s + window_s)/dt_s, the
/// periodic mode's steps per period × (max_settle_periods + window_periods + 1). Beyond it a
/// point would run for days, and step counts near 2⁵³ no longer convert exactly between
/// `f64` and `u64`.
pub const MAX_STEPS_PER_POINT: f64 = 1.0e12;

/// Largest |angle| \[rad\] a sound state may hold in θ1, θ3, θ5 and the mesh phase ψ = N1·θP,
/// the arguments of the joints' and the mesh's `sin`/`cos`: below it the batch's kernels
/// reduce their argument exactly and agree with libm to about an ulp (beyond 2²⁰·π/2 ≈ 1.6e6
/// their error grows with |x|, and past 2⁵⁰ they return NaN where libm does not).
pub const MAX_ANGLE_RAD: f64 = 1.0e6;

/// Largest mesh (or ripple) phase a fixed-mode run may reach at its nominal speed \[rad\]:
/// half of [`MAX_ANGLE_RAD`], so that only a state that runs away crosses that limit.
pub const MAX_NOMINAL_PHASE_RAD: f64 = 0.5 * MAX_ANGLE_RAD;

/// Largest static twist |T|/k of a shaft under the mean torque \[rad\] (57°).
pub const MAX_STATIC_TWIST_RAD: f64 = 1.0;

/// Description of one named parameter.
#[derive(Clone, Copy)]
pub struct ParamSpec {
    /// Canonical snake_case name; carries the unit.
    pub name: &'static str,
    /// Unit, as printed.
    pub unit: &'static str,
    /// Default value (NaN for an optional parameter given no value).
    pub default: f64,
    /// How the value is read.
    pub kind: Kind,
    /// Lower end of the allowed range.
    pub min: Bound,
    /// Upper end of the allowed range.
    pub max: Bound,
    /// The design range of the paper, where it gives one (Table 5, Sec. 2.1.2).
    pub design_range: Option<(f64, f64)>,
    /// Where the default comes from.
    pub source: &'static str,
    /// What the quantity is.
    pub doc: &'static str,
    /// Where the value lives: a field of [`Params`] or of [`Simulation`].
    pub access: Access,
}

/// Where a named value lives, with its getter and (unchecked) setter.
#[derive(Clone, Copy)]
pub enum Access {
    /// A physical quantity: a field of [`Params`].
    Physics {
        /// Reads the value.
        get: fn(&Params) -> f64,
        /// Writes the value (unchecked; see [`Params::set`]).
        set: fn(&mut Params, f64),
    },
    /// A simulation setting: a field of [`Simulation`].
    Simulation {
        /// Reads the value.
        get: fn(&Simulation) -> f64,
        /// Writes the value (unchecked; see [`Simulation::set`]).
        set: fn(&mut Simulation, f64),
    },
}

impl std::fmt::Debug for ParamSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParamSpec")
            .field("name", &self.name)
            .field("unit", &self.unit)
            .field("default", &self.default)
            .finish()
    }
}

impl ParamSpec {
    /// Whether this is a simulation setting ([`Simulation`]) rather than a physical parameter.
    pub fn is_simulation(&self) -> bool {
        matches!(self.access, Access::Simulation { .. })
    }

    /// The value in `case`.
    pub fn get(&self, case: &Case) -> f64 {
        match self.access {
            Access::Physics { get, .. } => get(&case.params),
            Access::Simulation { get, .. } => get(&case.simulation),
        }
    }

    /// Writes `value` into `case` without checking it (see [`Case::set`] for the checked form).
    pub fn set_unchecked(&self, case: &mut Case, value: f64) {
        match self.access {
            Access::Physics { set, .. } => set(&mut case.params, value),
            Access::Simulation { set, .. } => set(&mut case.simulation, value),
        }
    }

    /// The allowed range in words, e.g. `> 0 kg·m²` or `[0, 30) °`.
    pub fn allowed(&self) -> String {
        let unit = if self.unit == "-" { "" } else { self.unit };
        let kind = match self.kind {
            Kind::Flag => return "0 (off) or 1 (on), or false/true".to_string(),
            Kind::Integer => "a whole number ",
            _ => "",
        };
        let lo = self.min.value.is_finite();
        let hi = self.max.value.is_finite();
        let range = match (lo, hi) {
            (false, false) => "any finite value".to_string(),
            (true, false) => format!(
                "{} {} {unit}",
                if self.min.inclusive { "≥" } else { ">" },
                self.min.value
            ),
            (false, true) => format!(
                "{} {} {unit}",
                if self.max.inclusive { "≤" } else { "<" },
                self.max.value
            ),
            (true, true) => format!(
                "{}{}, {}{} {unit}",
                if self.min.inclusive { "[" } else { "(" },
                self.min.value,
                self.max.value,
                if self.max.inclusive { "]" } else { ")" }
            ),
        };
        let absent = if self.kind == Kind::Optional {
            " (or absent)"
        } else {
            ""
        };
        format!("{kind}{}{absent}", range.trim_end())
    }

    /// Checks one value against this parameter's kind and range.
    pub fn check(&self, value: f64) -> Result<(), ModelError> {
        let bad = || ModelError::InvalidParameter {
            name: self.name.to_string(),
            value,
            allowed: self.allowed(),
        };
        if self.kind == Kind::Optional && value.is_nan() {
            return Ok(());
        }
        if !value.is_finite() {
            return Err(bad());
        }
        match self.kind {
            Kind::Flag if value != 0.0 && value != 1.0 => return Err(bad()),
            Kind::Integer if value.fract() != 0.0 => return Err(bad()),
            _ => {}
        }
        let above = if self.min.inclusive {
            value >= self.min.value
        } else {
            value > self.min.value
        };
        let below = if self.max.inclusive {
            value <= self.max.value
        } else {
            value < self.max.value
        };
        if above && below {
            Ok(())
        } else {
            Err(bad())
        }
    }
}

macro_rules! params {
    (
        physics {$(
            $(#[doc = $doc:literal])+
            $name:ident : $unit:literal = $default:expr, $kind:ident, $min:expr, $max:expr,
            $source:literal $(, design $dlo:expr => $dhi:expr)? ;
        )*}
        simulation {$(
            $(#[doc = $sdoc:literal])+
            $sname:ident : $sunit:literal = $sdefault:expr, $skind:ident, $smin:expr,
            $smax:expr, $ssource:literal ;
        )*}
    ) => {
        /// One physical parameter set: every quantity of the driveline in the unit its name
        /// carries. How it is solved (time step, steady-state rule) is a [`Simulation`].
        ///
        /// Build with [`Params::default`] (docs/model.md section 9) and change by field or by name
        /// ([`Params::set`]); check with [`Params::validate`] before integrating.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Params {
            $( $(#[doc = $doc])+ pub $name: f64, )*
        }

        impl Default for Params {
            fn default() -> Self {
                Self { $( $name: $default, )* }
            }
        }

        /// The simulation setting: how a parameter set is solved (docs/model.md §7, §7b) — the
        /// RK4 step, and either the periodic steady state's rule or the fixed mode's settling
        /// time and window. One setting is chosen per study and shared by all its points.
        ///
        /// Stored like [`Params`], one `f64` per named setting (the flag as 0 or 1, the period
        /// counts as whole numbers), so that both are listed, set and checked by name through
        /// the one table [`PARAMS`].
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Simulation {
            $( $(#[doc = $sdoc])+ pub $sname: f64, )*
        }

        impl Default for Simulation {
            fn default() -> Self {
                Self { $( $sname: $sdefault, )* }
            }
        }

        /// The names of the simulation setting, in the order of [`PARAMS`] (where they come
        /// last).
        pub const SIMULATION_NAMES: &[&str] = &[$( stringify!($sname), )*];

        /// Every name a case accepts, in the order `sweep params` prints them: the physical
        /// parameters ([`Params`]), then the simulation setting ([`Simulation`]).
        pub static PARAMS: &[ParamSpec] = &[
            $( ParamSpec {
                name: stringify!($name),
                unit: $unit,
                default: $default,
                kind: Kind::$kind,
                min: $min,
                max: $max,
                design_range: params!(@design $($dlo, $dhi)?),
                source: $source,
                doc: concat!($($doc),+),
                access: Access::Physics {
                    get: |p| p.$name,
                    set: |p, v| p.$name = v,
                },
            }, )*
            $( ParamSpec {
                name: stringify!($sname),
                unit: $sunit,
                default: $sdefault,
                kind: Kind::$skind,
                min: $smin,
                max: $smax,
                design_range: None,
                source: $ssource,
                doc: concat!($($sdoc),+),
                access: Access::Simulation {
                    get: |s| s.$sname,
                    set: |s, v| s.$sname = v,
                },
            }, )*
        ];
    };
    (@design) => { None };
    (@design $lo:expr, $hi:expr) => { Some(($lo, $hi)) };
}

/// Number of harmonics kept for the mesh-stiffness ripple and for the transmission error.
pub const HARMONICS: usize = 4;

params! {
    physics {
    // --- Torsion: inertias -----------------------------------------------------------------
    /// Motor + flywheel inertia J_fw on node θ1 (design variable).
    flywheel_inertia_kgm2: "kg·m²" = 0.2, Real, ge(1e-6), le(1e4), "paper Table 5", design 0.1 => 0.3;
    /// J1: output yoke of joint 1 and front of the intermediate shaft (node θ2).
    j1_kgm2: "kg·m²" = 0.00095, Real, ge(1e-6), le(1e4), "paper Table 1";
    /// J2: rear of the intermediate shaft, input yoke of joint 2 (node θ3).
    j2_kgm2: "kg·m²" = 0.00211, Real, ge(1e-6), le(1e4), "paper Table 1";
    /// J3: output yoke of joint 2, front of the main shaft (node θ4).
    j3_kgm2: "kg·m²" = 0.00238, Real, ge(1e-6), le(1e4), "paper Table 1";
    /// J4: rear of the main shaft, input yoke of joint 3 (node θ5).
    j4_kgm2: "kg·m²" = 0.00198, Real, ge(1e-6), le(1e4), "paper Table 1";
    /// J5: output yoke of joint 3, front of the pinion shaft (node θ6).
    j5_kgm2: "kg·m²" = 0.000955, Real, ge(1e-6), le(1e4), "paper Table 1";
    /// J6: hypoid pinion (node θP).
    j6_kgm2: "kg·m²" = 0.0171, Real, ge(1e-6), le(1e4), "paper Table 1";
    /// J7: ring gear + differential carrier (node θG), ≈ mG·R2².
    j7_kgm2: "kg·m²" = 0.032, Real, ge(1e-6), le(1e4), "assumed (docs/model.md §9)";
    /// J8: left wheel + brake rotor (node θL).
    j8_kgm2: "kg·m²" = 1.5, Real, ge(1e-6), le(1e4), "assumed (docs/model.md §9)";
    /// J9: right wheel + brake rotor (node θR).
    j9_kgm2: "kg·m²" = 1.5, Real, ge(1e-6), le(1e4), "assumed (docs/model.md §9)";
    // --- Torsion: shafts -------------------------------------------------------------------
    /// k1: intermediate shaft torsional stiffness (ignored when `stiffness_from_geometry` = 1).
    k1_nm_per_rad: "N·m/rad" = 51945.0, Real, ge(1e-3), le(1e10), "paper Table 1";
    /// k2: main shaft torsional stiffness (ignored when `stiffness_from_geometry` = 1).
    k2_nm_per_rad: "N·m/rad" = 30031.0, Real, ge(1e-3), le(1e10), "paper Table 1";
    /// k3: pinion shaft torsional stiffness.
    k3_nm_per_rad: "N·m/rad" = 651.12, Real, ge(1e-3), le(1e10), "paper Table 1";
    /// k4: left half-shaft torsional stiffness.
    k4_nm_per_rad: "N·m/rad" = 8000.0, Real, ge(1e-3), le(1e10), "assumed (docs/model.md §9)";
    /// k5: right half-shaft torsional stiffness.
    k5_nm_per_rad: "N·m/rad" = 8000.0, Real, ge(1e-3), le(1e10), "assumed (docs/model.md §9)";
    /// c1: intermediate shaft damping (used when `shaft_damping_ratio` is absent).
    c1_nms_per_rad: "N·m·s/rad" = 1.3, Real, ge(0.0), le(1e8), "paper Table 1";
    /// c2: main shaft damping (used when `shaft_damping_ratio` is absent).
    c2_nms_per_rad: "N·m·s/rad" = 1.3, Real, ge(0.0), le(1e8), "paper Table 1";
    /// c3: pinion shaft damping (used when `shaft_damping_ratio` is absent).
    c3_nms_per_rad: "N·m·s/rad" = 0.44, Real, ge(0.0), le(1e8), "paper Table 1";
    /// c4: left half-shaft damping (used when `shaft_damping_ratio` is absent).
    c4_nms_per_rad: "N·m·s/rad" = 10.0, Real, ge(0.0), le(1e8), "assumed (docs/model.md §3)";
    /// c5: right half-shaft damping (used when `shaft_damping_ratio` is absent).
    c5_nms_per_rad: "N·m·s/rad" = 10.0, Real, ge(0.0), le(1e8), "assumed (docs/model.md §3)";
    /// Shaft damping ratio ς of Eq. 3; when given, c1…c5 all follow from it and the end inertias.
    shaft_damping_ratio: "-" = f64::NAN, Optional, ge(0.0), le(10.0), "paper Eq. 3 (absent: Table 1 c1–c3, assumed c4, c5)", design 0.005 => 0.075;
    /// 1 = k1, k2 from Eq. 2 and the tube geometry below; 0 = Table 1's k1, k2.
        stiffness_from_geometry: "-" = 0.0, Flag, ANY_LO, ANY_HI, "docs/model.md §3 option";
    /// Propeller-shaft tube outer diameter D (Eq. 2).
    tube_outer_diameter_mm: "mm" = 60.0, Real, gt(0.0), le(1e3), "assumed (docs/model.md §6)";
    /// Propeller-shaft tube inner diameter d (Eq. 2), below D.
    tube_inner_diameter_mm: "mm" = 54.0, Real, ge(0.0), le(1e3), "assumed (docs/model.md §6)";
    /// Tube shear modulus G (Eq. 2).
    shear_modulus_gpa: "GPa" = 80.0, Real, gt(0.0), le(1e3), "assumed (docs/model.md §6)";
    /// l1: intermediate shaft length, joint 1 to joint 2.
    intermediate_shaft_length_mm: "mm" = 673.9, Real, ge(10.0), le(1e4), "assumed (docs/model.md §6)";
    /// l2: main shaft length, joint 2 to joint 3.
    main_shaft_length_mm: "mm" = 1165.6, Real, ge(10.0), le(1e4), "assumed (docs/model.md §6)";
    // --- Cardan joints ---------------------------------------------------------------------
    /// α1: bend angle of joint 1.
        alpha1_deg: "°" = 0.5, Real, ge(0.0), lt(30.0), "assumed, calibrated to Fig. 10 (docs/model.md §9)";
    /// α2: bend angle of joint 2.
        alpha2_deg: "°" = 0.1, Real, ge(0.0), lt(30.0), "assumed, calibrated to Fig. 10 (docs/model.md §9)";
    /// α3: bend angle of joint 3.
        alpha3_deg: "°" = 0.5, Real, ge(0.0), lt(30.0), "assumed, calibrated to Fig. 10 (docs/model.md §9)";
    /// φ1: phase of joint 1 (its input yoke angle offset).
    joint1_phase_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §2)";
    /// φ2: phase of joint 2.
    joint2_phase_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §2)";
    /// φ3: phase of joint 3.
    joint3_phase_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §2)";
    // --- Intermediate support --------------------------------------------------------------
    /// Support span s: distance from the support to joint 2 along the intermediate shaft, below l1.
    support_span_mm: "mm" = 82.5, Real, ge(MIN_LEVER_MM), le(1e4), "paper Table 5 (definition assumed, docs/model.md §6)", design 40.0 => 120.0;
    /// Effective mass mm of the intermediate support.
    support_mass_kg: "kg" = 2.5, Real, ge(1e-3), le(1e4), "assumed (docs/model.md §9)";
    /// cY: support damping, horizontal.
    support_damping_y_ns_per_m: "N·s/m" = 30.0, Real, ge(0.0), le(1e8), "assumed (docs/model.md §9)";
    /// cZ: support damping, vertical.
    support_damping_z_ns_per_m: "N·s/m" = 30.0, Real, ge(0.0), le(1e8), "assumed (docs/model.md §9)";
    /// kb: support bracket stiffness (in series with the bushing, Eq. 4).
    bracket_stiffness_n_per_mm: "N/mm" = 475.0, Real, gt(0.0), le(1e9), "paper Sec. 2.1.1";
    /// ks: support rubber bushing stiffness (in series with the bracket, Eq. 4).
    bushing_stiffness_n_per_mm: "N/mm" = 45.0, Real, gt(0.0), le(1e9), "paper Sec. 2.1.1";
    // --- Hypoid gear pair: geometry --------------------------------------------------------
    /// N1: pinion tooth count.
    pinion_teeth: "-" = 10.0, Integer, ge(1.0), le(1000.0), "paper Table 2";
    /// N2: ring-gear tooth count.
    gear_teeth: "-" = 41.0, Integer, ge(1.0), le(1000.0), "paper Table 2";
    /// δ1: pinion pitch cone angle.
        pinion_pitch_cone_deg: "°" = 12.75, Real, ge(0.0), lt(90.0), "paper Table 2";
    /// αn: average pressure angle.
        pressure_angle_deg: "°" = 21.25, Real, ge(0.0), lt(90.0), "paper Table 2";
    /// β1_ref: pinion mean spiral angle at the reference offset.
        pinion_spiral_ref_deg: "°" = 47.97, Real, ge(0.0), lt(90.0), "paper Table 2";
    /// β2: ring-gear mean spiral angle, below β1_ref.
        gear_spiral_deg: "°" = 28.27, Real, ge(0.0), lt(90.0), "paper Table 2";
    /// R1_ref: pinion mean radius at the reference offset.
    pinion_radius_ref_mm: "mm" = 18.8, Real, ge(0.1), le(1e4), "paper Table 2";
    /// R2: ring-gear mean radius; recorded for reference only — the equations use λG = λP·N2/N1 (docs/model.md §5).
    gear_radius_mm: "mm" = 71.7, Real, gt(0.0), le(1e5), "paper Table 2";
    /// E_ref: the axis offset at which Table 2's spiral angles hold (calibrates R_ε).
    offset_ref_mm: "mm" = 38.0, Real, gt(0.0), le(1e4), "paper Table 5 (current design)";
    /// E: hypoid axis offset (design variable); |E| below R_ε = E_ref/sin(β1_ref − β2).
    axis_offset_mm: "mm" = 38.0, Real, gt(-1e4), lt(1e4), "paper Table 5 (effect assumed, docs/model.md §5)", design 20.0 => 60.0;
    // --- Hypoid gear pair: bodies and bearings ---------------------------------------------
    /// mP: pinion mass.
    pinion_mass_kg: "kg" = 1.037, Real, ge(1e-3), le(1e4), "paper Table 3";
    /// mG: ring gear mass.
    gear_mass_kg: "kg" = 6.162, Real, ge(1e-3), le(1e4), "paper Table 3";
    /// kPX: pinion bearing stiffness, axial X.
    pinion_bearing_kx_n_per_m: "N/m" = 8.6e8, Real, gt(0.0), le(1e13), "paper Table 3";
    /// kPY: pinion bearing stiffness, Y.
    pinion_bearing_ky_n_per_m: "N/m" = 1.6e9, Real, gt(0.0), le(1e13), "paper Table 3";
    /// kPZ: pinion bearing stiffness, tangential Z.
    pinion_bearing_kz_n_per_m: "N/m" = 1.6e9, Real, gt(0.0), le(1e13), "paper Table 3";
    /// kGX: gear bearing stiffness, X.
    gear_bearing_kx_n_per_m: "N/m" = 2.8e9, Real, gt(0.0), le(1e13), "paper Table 3";
    /// kGY: gear bearing stiffness, Y.
    gear_bearing_ky_n_per_m: "N/m" = 6.9e8, Real, gt(0.0), le(1e13), "paper Table 3";
    /// kGZ: gear bearing stiffness, Z.
    gear_bearing_kz_n_per_m: "N/m" = 2.8e9, Real, gt(0.0), le(1e13), "paper Table 3";
    /// cPX: pinion bearing damping, X.
    pinion_bearing_cx_ns_per_m: "N·s/m" = 1050.0, Real, ge(0.0), le(1e8), "paper Table 3";
    /// cPY: pinion bearing damping, Y.
    pinion_bearing_cy_ns_per_m: "N·s/m" = 1050.0, Real, ge(0.0), le(1e8), "paper Table 3";
    /// cPZ: pinion bearing damping, Z.
    pinion_bearing_cz_ns_per_m: "N·s/m" = 1050.0, Real, ge(0.0), le(1e8), "paper Table 3";
    /// cGX: gear bearing damping, X.
    gear_bearing_cx_ns_per_m: "N·s/m" = 1000.0, Real, ge(0.0), le(1e8), "paper Table 3";
    /// cGY: gear bearing damping, Y.
    gear_bearing_cy_ns_per_m: "N·s/m" = 1000.0, Real, ge(0.0), le(1e8), "paper Table 3";
    /// cGZ: gear bearing damping, Z.
    gear_bearing_cz_ns_per_m: "N·s/m" = 1000.0, Real, ge(0.0), le(1e8), "paper Table 3";
    // --- Hypoid gear pair: mesh ------------------------------------------------------------
    /// k_m: mean mesh stiffness along the line of action.
    mesh_stiffness_n_per_m: "N/m" = 2.0e8, Real, gt(0.0), le(1e13), "assumed (docs/model.md §9)";
    /// a_1: relative mesh-stiffness ripple at the mesh order (Eq. 25); Σ|a_i| below 1.
        mesh_ripple_amp_1: "-" = 0.10, Real, ge(0.0), lt(1.0), "assumed (docs/model.md §9)";
    /// a_2: relative mesh-stiffness ripple at twice the mesh order.
        mesh_ripple_amp_2: "-" = 0.0, Real, ge(0.0), lt(1.0), "assumed (docs/model.md §5)";
    /// a_3: relative mesh-stiffness ripple at three times the mesh order.
        mesh_ripple_amp_3: "-" = 0.0, Real, ge(0.0), lt(1.0), "assumed (docs/model.md §5)";
    /// a_4: relative mesh-stiffness ripple at four times the mesh order.
        mesh_ripple_amp_4: "-" = 0.0, Real, ge(0.0), lt(1.0), "assumed (docs/model.md §5)";
    /// φ_k,1: phase of the first ripple harmonic.
    mesh_ripple_phase_1_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// φ_k,2: phase of the second ripple harmonic.
    mesh_ripple_phase_2_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// φ_k,3: phase of the third ripple harmonic.
    mesh_ripple_phase_3_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// φ_k,4: phase of the fourth ripple harmonic.
    mesh_ripple_phase_4_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// e_1: transmission-error amplitude at the mesh order (Eq. 29).
    te_amp_1_um: "µm" = 5.0, Real, ge(0.0), le(1e4), "assumed (docs/model.md §9)";
    /// e_2: transmission-error amplitude at twice the mesh order.
    te_amp_2_um: "µm" = 0.0, Real, ge(0.0), le(1e4), "assumed (docs/model.md §5)";
    /// e_3: transmission-error amplitude at three times the mesh order.
    te_amp_3_um: "µm" = 0.0, Real, ge(0.0), le(1e4), "assumed (docs/model.md §5)";
    /// e_4: transmission-error amplitude at four times the mesh order.
    te_amp_4_um: "µm" = 0.0, Real, ge(0.0), le(1e4), "assumed (docs/model.md §5)";
    /// φ_e,1: phase of the first transmission-error harmonic.
    te_phase_1_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// φ_e,2: phase of the second transmission-error harmonic.
    te_phase_2_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// φ_e,3: phase of the third transmission-error harmonic.
    te_phase_3_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// φ_e,4: phase of the fourth transmission-error harmonic.
    te_phase_4_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §5)";
    /// ξ: mesh damping ratio (Eq. 26), on the mean mesh stiffness.
    mesh_damping_ratio: "-" = 0.07, Real, ge(0.0), le(10.0), "assumed, inside the paper's 0.03–0.17", design 0.03 => 0.17;
    /// 1 = mesh damping acts always (paper); 0 = only while the teeth touch (|x_n| > b).
        mesh_damping_in_backlash: "-" = 1.0, Flag, ANY_LO, ANY_HI, "paper Eq. 24 (option docs/model.md §5)";
    /// Full backlash 2b (design variable).
    backlash_mm: "mm" = 0.15, Real, ge(0.0), le(10.0), "paper Table 5", design 0.1 => 0.2;
    // --- Operating point -------------------------------------------------------------------
    /// Ω: commanded motor speed.
    speed_rpm: "rpm" = 1500.0, Real, ge(0.0), le(1e5), "paper Sec. 3 (validation case)";
    /// T0: mean motor torque (the brakes take T0·i/2 each).
    torque_nm: "N·m" = 50.0, Real, ge(-1e6), le(1e6), "paper Sec. 3 (validation case)";
    /// Ta: amplitude of the fluctuating motor torque.
    fluct_torque_nm: "N·m" = 5.0, Real, ge(-1e6), le(1e6), "assumed (docs/model.md §4)";
    /// n_e: order of the fluctuating torque (per motor revolution).
    fluct_order: "-" = 2.0, Real, ge(0.0), le(100.0), "assumed: firing order of a four-cylinder engine";
    /// φ_f: phase of the fluctuating torque.
    fluct_phase_deg: "°" = 0.0, Real, PHASE_LO, PHASE_HI, "assumed (docs/model.md §4)";
    /// Run-up (fixed mode only): rate at which the governor's reference speed rises from runup_start_rpm to runup_end_rpm, after settle_s at the start speed; 0 = no run-up (the reference is speed_rpm).
    runup_rate_rpm_per_s: "rpm/s" = 0.0, Real, ge(0.0), le(1e5), "run-up transient (docs/model.md §4b)";
    /// Run-up: reference speed at the start, held for settle_s (replaces speed_rpm while runup_rate_rpm_per_s > 0).
    runup_start_rpm: "rpm" = 500.0, Real, ge(0.0), le(1e5), "run-up transient (docs/model.md §4b)";
    /// Run-up: reference speed at the end of the ramp, then held.
    runup_end_rpm: "rpm" = 4000.0, Real, ge(0.0), le(1e5), "run-up transient (docs/model.md §4b)";
    /// f_c: speed-governor bandwidth (0 removes the governor).
    governor_bandwidth_hz: "Hz" = 2.0, Real, ge(0.0), le(1e3), "assumed (docs/model.md §4)";
    /// ζ_c: speed-governor damping ratio.
    governor_damping_ratio: "-" = 0.7, Real, ge(0.0), le(100.0), "assumed (docs/model.md §4)";
    }
    simulation {
    /// RK4 time step; at most the stability bound 2.78/ω_max.
    dt_s: "s" = 1.0e-5, Real, gt(0.0), le(1.0), "docs/model.md §7";
    /// Fixed mode only: settling time before the measurement window; a whole multiple of dt_s (not used in the periodic mode).
    settle_s: "s" = 1.0, Real, ge(0.0), le(1e7), "docs/model.md §7 (fixed mode only)";
    /// Fixed mode only: measurement window; a whole multiple of dt_s (not used in the periodic mode).
    window_s: "s" = 0.4, Real, gt(0.0), le(1e7), "docs/model.md §7 (fixed mode only)";
    /// 1 = measure on the periodic steady state (default); 0 = the fixed mode: settle_s, then window_s.
        periodic_steady_state: "-" = 1.0, Flag, ANY_LO, ANY_HI, "docs/model.md §7b";
    /// Periodic mode: a point is settled when its steady_error (estimated largest relative error of the measures) is at most this.
        steady_tol: "-" = 1.0e-6, Real, gt(0.0), lt(1.0), "docs/model.md §7b";
    /// Periodic mode: periods allowed before the window; a point not settled by then is `not_settled`.
        max_settle_periods: "-" = 2000.0, Integer, ge(1.0), MAX_PERIODS, "docs/model.md §7b";
    /// Periodic mode: whole periods in the measurement window.
        window_periods: "-" = 1.0, Integer, ge(1.0), MAX_PERIODS, "docs/model.md §7b";
    /// Periodic mode: 1 = the Floquet multipliers of every period-1 orbit found (31 more periods per point; an orbit with a multiplier outside the unit circle is `unstable`); 0 = only where the search takes them anyway (default).
        floquet: "-" = 0.0, Flag, ANY_LO, ANY_HI, "docs/model.md §7d";
    /// Periodic mode: 1 = start each search at the harmonic-balance orbit of the averaged model where it holds (default: about 2 periods a smooth point instead of 5, for about 0.36 ms of work a point); 0 = at the initial condition, the search of earlier versions bit for bit.
        harmonic_start: "-" = 1.0, Flag, ANY_LO, ANY_HI, "docs/model.md §7b";
    }
}

/// The description of the parameter called `name`, if the model has one.
pub fn spec(name: &str) -> Option<&'static ParamSpec> {
    PARAMS.iter().find(|s| s.name == name)
}

/// The known names closest to `name`, best first (at most three).
pub fn closest_names(name: &str) -> Vec<String> {
    let mut scored: Vec<(f64, &str)> = PARAMS
        .iter()
        .map(|s| (strsim::jaro_winkler(name, s.name), s.name))
        .filter(|(score, _)| *score > 0.7)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored
        .into_iter()
        .take(3)
        .map(|(_, n)| n.to_string())
        .collect()
}

/// The description of `name`, or an error that suggests the closest known names.
pub fn lookup(name: &str) -> Result<&'static ParamSpec, ModelError> {
    spec(name).ok_or_else(|| ModelError::UnknownParameter {
        name: name.to_string(),
        suggestions: closest_names(name),
    })
}

/// One case as the front ends name it: a physical parameter set and the simulation setting
/// it is solved with. Every name of [`PARAMS`] is a field of one of the two.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Case {
    /// The physical parameters.
    pub params: Params,
    /// How they are solved.
    pub simulation: Simulation,
}

impl Case {
    /// The value called `name` (a parameter or a simulation setting).
    pub fn get(&self, name: &str) -> Result<f64, ModelError> {
        Ok(lookup(name)?.get(self))
    }

    /// Sets the value called `name`, checking its kind and range (not the checks that involve
    /// several values: see [`Case::validate`]). The one "set by name" of the front ends.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ModelError> {
        let spec = lookup(name)?;
        spec.check(value)?;
        spec.set_unchecked(self, value);
        Ok(())
    }

    /// [`Params::validate`] of the parameters with this case's simulation setting.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.params.validate(&self.simulation)
    }
}

/// The error of a caller of the wrong type: `name` is a simulation setting (`simulation`) or
/// a physical parameter.
fn wrong_kind(name: &str, simulation: bool) -> ModelError {
    ModelError::WrongKind {
        name: name.to_string(),
        simulation,
    }
}

impl Params {
    /// The value of the physical parameter called `name` (a simulation setting is not one:
    /// see [`Case::get`]).
    pub fn get(&self, name: &str) -> Result<f64, ModelError> {
        match lookup(name)?.access {
            Access::Physics { get, .. } => Ok(get(self)),
            Access::Simulation { .. } => Err(wrong_kind(name, true)),
        }
    }

    /// Sets the physical parameter called `name`, checking its kind and range (not the checks
    /// that involve several parameters: see [`Params::validate`]).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ModelError> {
        let spec = lookup(name)?;
        match spec.access {
            Access::Physics { set, .. } => {
                spec.check(value)?;
                set(self, value);
                Ok(())
            }
            Access::Simulation { .. } => Err(wrong_kind(name, true)),
        }
    }

    /// Mesh-stiffness ripple amplitudes a_i, i = 1…[`HARMONICS`].
    pub fn mesh_ripple_amps(&self) -> [f64; HARMONICS] {
        [
            self.mesh_ripple_amp_1,
            self.mesh_ripple_amp_2,
            self.mesh_ripple_amp_3,
            self.mesh_ripple_amp_4,
        ]
    }

    /// Mesh-stiffness ripple phases φ_k,i [°].
    pub fn mesh_ripple_phases_deg(&self) -> [f64; HARMONICS] {
        [
            self.mesh_ripple_phase_1_deg,
            self.mesh_ripple_phase_2_deg,
            self.mesh_ripple_phase_3_deg,
            self.mesh_ripple_phase_4_deg,
        ]
    }

    /// Transmission-error amplitudes e_i \[µm\].
    pub fn te_amps_um(&self) -> [f64; HARMONICS] {
        [
            self.te_amp_1_um,
            self.te_amp_2_um,
            self.te_amp_3_um,
            self.te_amp_4_um,
        ]
    }

    /// Transmission-error phases φ_e,i [°].
    pub fn te_phases_deg(&self) -> [f64; HARMONICS] {
        [
            self.te_phase_1_deg,
            self.te_phase_2_deg,
            self.te_phase_3_deg,
            self.te_phase_4_deg,
        ]
    }

    /// R_ε = E_ref / sin(β1_ref − β2) \[mm\]: the radius that turns an axis offset into the
    /// offset angle ε (docs/model.md §5).
    pub fn offset_radius_mm(&self) -> f64 {
        self.offset_ref_mm
            / (self.pinion_spiral_ref_deg - self.gear_spiral_deg)
                .to_radians()
                .sin()
    }
}

impl Simulation {
    /// Sets the simulation setting called `name`, checking its kind and range.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ModelError> {
        let spec = lookup(name)?;
        match spec.access {
            Access::Simulation { set, .. } => {
                spec.check(value)?;
                set(self, value);
                Ok(())
            }
            Access::Physics { .. } => Err(wrong_kind(name, false)),
        }
    }

    /// Whether points are measured on the periodic steady state (else the fixed mode).
    pub fn periodic(&self) -> bool {
        self.periodic_steady_state != 0.0
    }

    /// Number of RK4 steps in the settling time (fixed mode).
    pub fn settle_steps(&self) -> u64 {
        (self.settle_s / self.dt_s).round() as u64
    }

    /// Number of RK4 steps (and samples) in the measurement window, N_w (fixed mode).
    pub fn window_steps(&self) -> u64 {
        (self.window_s / self.dt_s).round() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn required_names_exist() {
        for name in [
            "flywheel_inertia_kgm2",
            "support_span_mm",
            "axis_offset_mm",
            "backlash_mm",
            "shaft_damping_ratio",
            "mesh_damping_ratio",
            "speed_rpm",
            "torque_nm",
            "fluct_torque_nm",
            "fluct_order",
            "fluct_phase_deg",
            "alpha1_deg",
            "alpha2_deg",
            "alpha3_deg",
            "mesh_stiffness_n_per_m",
            "support_mass_kg",
            "dt_s",
            "settle_s",
            "window_s",
            "stiffness_from_geometry",
            "mesh_damping_in_backlash",
        ] {
            assert!(spec(name).is_some(), "{name} missing");
        }
    }

    #[test]
    fn names_are_unique_and_defaults_valid() {
        let mut names: Vec<_> = PARAMS.iter().map(|s| s.name).collect();
        names.sort();
        let n = names.len();
        names.dedup();
        assert_eq!(names.len(), n);
        Params::default()
            .validate_without_stability(&Simulation::default())
            .unwrap();
    }

    #[test]
    fn get_set_round_trip_by_name() {
        let mut case = Case::default();
        for (i, s) in PARAMS.iter().enumerate() {
            let v = match s.kind {
                Kind::Flag => 1.0 - s.default,
                Kind::Integer => s.default + 1.0,
                _ if s.default.is_nan() => 0.01,
                _ => s.default * 1.01 + 1e-3 * (i as f64 + 1.0) * f64::from(s.default == 0.0),
            };
            let before = case;
            s.set_unchecked(&mut case, v);
            assert_eq!(case.get(s.name).unwrap(), v, "{}", s.name);
            // the other half of the case is untouched
            if s.is_simulation() {
                assert_eq!(case.params, before.params, "{} is a setting", s.name);
            } else {
                assert_eq!(case.simulation, before.simulation, "{} is physics", s.name);
            }
        }
    }

    #[test]
    fn unknown_name_suggests_closest() {
        let err = Params::default().set("flywheel_inertia", 0.2).unwrap_err();
        match err {
            ModelError::UnknownParameter { suggestions, .. } => {
                assert_eq!(suggestions[0], "flywheel_inertia_kgm2")
            }
            e => panic!("{e}"),
        }
    }

    #[test]
    fn range_errors_name_the_parameter() {
        let mut p = Params::default();
        let e = p.set("alpha2_deg", 30.0).unwrap_err().to_string();
        assert!(e.contains("alpha2_deg") && e.contains("[0, 30)"), "{e}");
        assert!(p.set("support_mass_kg", 0.0).is_err());
        assert!(p.set("backlash_mm", -0.01).is_err());
        assert!(p.set("mesh_damping_ratio", -0.1).is_err());
        assert!(p.set("pinion_teeth", 10.5).is_err());
        assert!(p.set("stiffness_from_geometry", 0.5).is_err());
        let sim = Simulation::default();
        p.support_span_mm = 673.9;
        let e = p.validate_without_stability(&sim).unwrap_err().to_string();
        assert!(e.contains("support_span_mm"), "{e}");
        let p = Params::default();
        let mut fixed = sim;
        fixed.periodic_steady_state = 0.0;
        fixed.settle_s = 0.100_005;
        let e = p
            .validate_without_stability(&fixed)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("settle_s") && e.contains("whole multiple"),
            "{e}"
        );
        let mut p = Params::default();
        p.axis_offset_mm = 120.0;
        assert!(p.validate_without_stability(&sim).is_err());
    }

    #[test]
    fn each_name_sets_its_own_half_of_a_case() {
        // the simulation setting is the table's tail, and only a Case (or Simulation) sets it
        let first = PARAMS.iter().position(|s| s.is_simulation()).unwrap();
        assert!(PARAMS[first..].iter().all(|s| s.is_simulation()));
        let names: Vec<_> = PARAMS[first..].iter().map(|s| s.name).collect();
        assert_eq!(names, SIMULATION_NAMES);
        let mut case = Case::default();
        case.set("steady_tol", 1e-7).unwrap();
        case.set("backlash_mm", 0.12).unwrap();
        assert_eq!(case.simulation.steady_tol, 1e-7);
        assert_eq!(case.params.backlash_mm, 0.12);
        assert!(case.set("steady_tol", 0.0).is_err());
        let mut p = Params::default();
        let e = p.set("dt_s", 2e-5).unwrap_err().to_string();
        assert!(e.contains("simulation setting"), "{e}");
        let mut sim = Simulation::default();
        assert!(sim.set("backlash_mm", 0.1).is_err());
        sim.set("window_periods", 3.0).unwrap();
        assert_eq!(sim.window_periods, 3.0);
    }

    #[test]
    fn offset_radius_matches_model_md() {
        // docs/model.md §5: R_ε = 38 mm / sin(47.97° − 28.27°) = 112.73 mm.
        let r = Params::default().offset_radius_mm();
        assert!((r - 112.73).abs() < 0.01, "{r}");
    }
}
