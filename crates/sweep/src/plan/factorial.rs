//! The full-factorial design: every combination of each variable's levels. Point `i` is
//! read as a mixed-radix number over the level counts, the last variable varying fastest,
//! so no grid is ever built and any point is found from its index alone.

use crate::study::sweep_file::{Levels, Ordered};

use super::{no_vars, unit, Generator, Resolved, Variable};

/// The full-factorial design's generator, variables and size.
pub(super) fn resolve(vars: &Ordered<Levels>) -> Result<Resolved, String> {
    if vars.0.is_empty() {
        return Err(no_vars("full_factorial"));
    }
    let mut levels = Vec::new();
    let mut variables = Vec::new();
    let mut points: u64 = 1;
    for (name, l) in &vars.0 {
        let vals = factorial_levels(name, l)?;
        points = points.checked_mul(vals.len() as u64).ok_or_else(|| {
            "design.full_factorial: the number of points overflows 2^64".to_string()
        })?;
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        variables.push(Variable {
            name: name.clone(),
            unit: unit(name),
            min: lo,
            max: hi,
            law: format!("{} levels", vals.len()),
        });
        levels.push(vals);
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
pub(super) fn point(levels: &[Vec<f64>], i: u64) -> Vec<f64> {
    let mut rest = i;
    let mut out = vec![0.0; levels.len()];
    for (k, l) in levels.iter().enumerate().rev() {
        let n = l.len() as u64;
        out[k] = l[(rest % n) as usize];
        rest /= n;
    }
    out
}

/// The level list of a full-factorial variable.
fn factorial_levels(name: &str, l: &Levels) -> Result<Vec<f64>, String> {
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
            Ok(v.clone())
        }
        (None, Some(lo), Some(hi), Some(n)) => {
            if n == 0 {
                return Err(format!(
                    "full_factorial variable `{name}`: levels must be at least 1"
                ));
            }
            if n == 1 {
                if lo != hi {
                    return Err(format!(
                        "full_factorial variable `{name}`: one level needs min = max"
                    ));
                }
                return Ok(vec![lo]);
            }
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(format!(
                    "full_factorial variable `{name}`: min ({lo}) must be finite and below max ({hi})"
                ));
            }
            let last = (n - 1) as f64;
            Ok((0..n)
                .map(|k| {
                    if k == n - 1 {
                        hi
                    } else {
                        lo + (hi - lo) * (k as f64 / last)
                    }
                })
                .collect())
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
}
