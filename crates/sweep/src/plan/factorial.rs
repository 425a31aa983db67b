//! The full-factorial design: every combination of each variable's levels. Point `i` is
//! read as a mixed-radix number over the level counts, the last variable varying fastest,
//! so no grid is ever built and any point is found from its index alone.

use drivesweep_model::params::{self, Kind};

use crate::study::sweep_file::{Levels, Ordered};

use super::{no_vars, spec_of, Generator, Resolved, Variable};

/// The levels of one variable, never expanded into a list: evenly spaced ones are computed
/// from their index, so a level count costs nothing before the size limit is checked.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum LevelList {
    /// `n` ≥ 1 evenly spaced levels from `lo` to `hi` inclusive (`lo` = `hi` when n = 1).
    Spaced { lo: f64, hi: f64, n: u64 },
    /// Explicit levels.
    Values(Vec<f64>),
}

impl LevelList {
    /// Number of levels.
    pub(super) fn len(&self) -> u64 {
        match self {
            LevelList::Spaced { n, .. } => *n,
            LevelList::Values(v) => v.len() as u64,
        }
    }

    /// Level `k` (< [`LevelList::len`]).
    pub(super) fn get(&self, k: u64) -> f64 {
        match self {
            LevelList::Spaced { lo, hi, n } => {
                if k + 1 >= *n {
                    *hi
                } else {
                    lo + (hi - lo) * (k as f64 / (n - 1) as f64)
                }
            }
            LevelList::Values(v) => v[k as usize],
        }
    }

    /// Whether every level is above the one before (true for a single level): for evenly
    /// spaced levels from their ends and count alone (each step `(hi − lo)/(n − 1)` well above
    /// the rounding of the levels), for explicit ones pair by pair.
    pub(super) fn rising(&self) -> bool {
        match self {
            LevelList::Spaced { lo, hi, n } => {
                *n < 2 || (hi - lo) / (n - 1) as f64 > 8.0 * f64::EPSILON * lo.abs().max(hi.abs())
            }
            LevelList::Values(v) => v.windows(2).all(|w| w[1] > w[0]),
        }
    }

    /// Smallest and largest level.
    fn extremes(&self) -> (f64, f64) {
        match self {
            LevelList::Spaced { lo, hi, .. } => (*lo, *hi),
            LevelList::Values(v) => (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
        }
    }
}

/// The full-factorial design's generator, variables and size. The size is the checked
/// product of the level counts, computed without expanding any level list.
pub(super) fn resolve(vars: &Ordered<Levels>) -> Result<Resolved, String> {
    if vars.0.is_empty() {
        return Err(no_vars("full_factorial"));
    }
    let mut levels = Vec::new();
    let mut variables = Vec::new();
    let mut points: u64 = 1;
    for (name, l) in &vars.0 {
        let list = factorial_levels(name, l)?;
        points = points.checked_mul(list.len()).ok_or_else(|| {
            format!(
                "design.full_factorial: the number of points (the product of the level counts, \
                 up to `{name}`) overflows 2^64 (allowed: at most {} points)",
                super::ABSOLUTE_MAX_POINTS
            )
        })?;
        let (lo, hi) = list.extremes();
        variables.push(Variable {
            spec: spec_of(name)?,
            min: lo,
            max: hi,
            law: format!("{} levels", list.len()),
        });
        levels.push(list);
    }
    Ok((
        "full_factorial",
        Generator::Factorial(levels),
        variables,
        points,
        Vec::new(),
    ))
}

/// The values at point `i`: mixed radix over the level lists, the last variable fastest.
pub(super) fn point(levels: &[LevelList], i: u64) -> Vec<f64> {
    let mut rest = i;
    let mut out = vec![0.0; levels.len()];
    for (k, l) in levels.iter().enumerate().rev() {
        let n = l.len();
        out[k] = l.get(rest % n);
        rest /= n;
    }
    out
}

/// The level list of a full-factorial variable. A whole-number or flag parameter must get
/// whole levels: explicit ones are each checked, evenly spaced ones need whole ends and a
/// whole step.
fn factorial_levels(name: &str, l: &Levels) -> Result<LevelList, String> {
    let whole = params::spec(name).is_some_and(|s| matches!(s.kind, Kind::Integer | Kind::Flag));
    let allowed = || params::spec(name).map_or(String::new(), |s| s.allowed());
    match (l.values.as_ref(), l.min, l.max, l.levels) {
        (Some(v), None, None, None) => {
            if v.is_empty() {
                return Err(format!(
                    "full_factorial variable `{name}`: `values` is empty"
                ));
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(format!(
                    "full_factorial variable `{name}`: value {x} is not finite"
                ));
            }
            if let Some(x) = v.iter().find(|x| whole && x.fract() != 0.0) {
                return Err(format!(
                    "full_factorial variable `{name}`: value {x} is not allowed: `{name}` takes whole values ({})",
                    allowed()
                ));
            }
            Ok(LevelList::Values(v.clone()))
        }
        (None, Some(lo), Some(hi), Some(n)) => {
            if n == 0 {
                return Err(format!(
                    "full_factorial variable `{name}`: levels must be at least 1 (allowed: 1 to {})",
                    super::ABSOLUTE_MAX_POINTS
                ));
            }
            if n > super::ABSOLUTE_MAX_POINTS {
                return Err(format!(
                    "full_factorial variable `{name}`: levels {n} is not allowed (allowed: 1 to {})",
                    super::ABSOLUTE_MAX_POINTS
                ));
            }
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(format!(
                    "full_factorial variable `{name}`: min ({lo}) and max ({hi}) must be finite"
                ));
            }
            if n == 1 {
                if lo != hi {
                    return Err(format!(
                        "full_factorial variable `{name}`: one level needs min = max"
                    ));
                }
            } else if lo >= hi {
                return Err(format!(
                    "full_factorial variable `{name}`: min ({lo}) must be finite and below max ({hi})"
                ));
            }
            if whole {
                // Whole ends and a whole step (hi − lo a multiple of n − 1), so every level
                // is a whole number.
                let span = hi - lo;
                let step_whole = n == 1 || (span / (n - 1) as f64).fract() == 0.0;
                if lo.fract() != 0.0 || hi.fract() != 0.0 || !step_whole {
                    return Err(format!(
                        "full_factorial variable `{name}`: {{min: {lo}, max: {hi}, levels: {n}}} gives \
                         levels that are not whole numbers, and `{name}` takes whole values ({}); \
                         list them as `values: [...]` or choose levels with max − min a multiple of levels − 1",
                        allowed()
                    ));
                }
            }
            Ok(LevelList::Spaced { lo, hi, n })
        }
        _ => Err(format!(
            "full_factorial variable `{name}`: give either {{min, max, levels}} or {{values: [...]}}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{plan, HEAD};

    #[test]
    fn factorial_points_are_mixed_radix_last_fastest() {
        let p = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    flywheel_inertia_kgm2: {{min: 0.1, max: 0.3, levels: 3}}\n    backlash_mm: {{values: [0.1, 0.2]}}\n"
        ))
        .unwrap();
        assert_eq!(p.points, 6);
        let pts: Vec<Vec<f64>> = (0..6).map(|i| p.point(i)).collect();
        assert_eq!(pts[0], vec![0.1, 0.1]);
        assert_eq!(pts[1], vec![0.1, 0.2]);
        assert_eq!(pts[2], vec![0.2, 0.1]);
        assert_eq!(pts[5], vec![0.3, 0.2]);
        // Every combination exactly once.
        let mut seen = pts.clone();
        seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
        seen.dedup();
        assert_eq!(seen.len(), 6);
    }

    #[test]
    fn huge_level_counts_are_refused_or_sized_without_being_built() {
        // Regression: `levels: 1000000000000` aborted on an 8 TB allocation,
        // `levels: 9223372036854775808` panicked (capacity overflow), three variables of 10^8
        // levels took 2.35 GB for 32 s.
        let start = std::time::Instant::now();
        let p = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    backlash_mm: {{min: 0.1, max: 0.2, levels: 1000000000000}}\n"
        ))
        .unwrap();
        assert_eq!(p.points, 1_000_000_000_000);
        assert!(p
            .check_size(false)
            .unwrap_err()
            .contains("limits.max_points"));
        assert_eq!(p.point(999_999_999_999), vec![0.2]);
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    backlash_mm: {{min: 0.1, max: 0.2, levels: 9223372036854775808}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("levels 9223372036854775808 is not allowed") && e.contains("1 to"),
            "{e}"
        );
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    backlash_mm: {{min: 0.1, max: 0.2, levels: 100000000}}\n    \
             torque_nm: {{min: 10, max: 20, levels: 100000000}}\n    speed_rpm: {{min: 1000, max: 2000, levels: 100000000}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("overflows") || e.contains("more than"), "{e}");
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    backlash_mm: {{min: 0.1, max: 0.2, levels: 4294967296}}\n    \
             torque_nm: {{min: 10, max: 20, levels: 4294967296}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("points"), "{e}");
        assert!(start.elapsed().as_secs_f64() < 2.0);
    }

    #[test]
    fn whole_number_parameters_get_whole_levels() {
        let p = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    pinion_teeth: {{min: 9, max: 11, levels: 3}}\n"
        ))
        .unwrap();
        assert_eq!(
            (0..3).map(|i| p.point(i)[0]).collect::<Vec<_>>(),
            [9.0, 10.0, 11.0]
        );
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    pinion_teeth: {{min: 9, max: 11, levels: 4}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("pinion_teeth") && e.contains("whole"), "{e}");
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    pinion_teeth: {{values: [9, 9.5]}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("9.5") && e.contains("whole"), "{e}");
    }
}
