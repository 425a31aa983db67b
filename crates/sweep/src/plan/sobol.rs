//! The Sobol design: the Sobol low-discrepancy sequence over bounded variables. Point `i`
//! is Sobol point i + 1 (the origin skipped), computed directly from the Gray code of its
//! index; in Saltelli's arrangement point `i` is row `i % (d + 2)` (A, B, then the d mixes
//! of A with one column of B) of base sample `i / (d + 2)`, A and B being the first and
//! last d dimensions of a 2d-dimensional point.

use crate::study::sweep_file::SobolDesign;

use super::{interval, no_vars, spec_of, Generator, Resolved, Variable};

/// The Sobol design's generator, variables, size and ranges.
pub(super) fn resolve(s: &SobolDesign) -> Result<Resolved, String> {
    if s.variables.0.is_empty() {
        return Err(no_vars("sobol.variables"));
    }
    let d = s.variables.0.len();
    if s.samples == 0 || s.samples >= (1u64 << 31) {
        return Err(format!(
            "design.sobol.samples: {} not allowed (1 to 2^31 − 1)",
            s.samples
        ));
    }
    let dims = if s.saltelli { 2 * d } else { d };
    let directions = sobol_directions(dims)?;
    let mut variables = Vec::new();
    let mut ranges = Vec::new();
    for (name, r) in &s.variables.0 {
        interval("sobol variable", name, r.min, r.max)?;
        variables.push(Variable {
            spec: spec_of(name)?,
            min: r.min,
            max: r.max,
            law: if s.saltelli {
                "Sobol (Saltelli)".into()
            } else {
                "Sobol".into()
            },
        });
        ranges.push((r.min, r.max));
    }
    let points = if s.saltelli {
        // checked: N < 2^31 and d is at most the table's dimensions, but say so if not
        s.samples.checked_mul(d as u64 + 2).ok_or_else(|| {
            format!(
                "design.sobol: samples × (variables + 2) overflows 2^64 (allowed: at most {} points)",
                super::ABSOLUTE_MAX_POINTS
            )
        })?
    } else {
        s.samples
    };
    Ok((
        "sobol",
        Generator::Sobol {
            directions,
            saltelli: s.saltelli,
        },
        variables,
        points,
        ranges,
    ))
}

/// The values at point `i`, scaled to the variables' `ranges`: Sobol point i + 1, or in
/// Saltelli's arrangement row `i % (d + 2)` of base sample `i / (d + 2)`.
pub(super) fn point(
    directions: &[[u32; 32]],
    saltelli: bool,
    ranges: &[(f64, f64)],
    i: u64,
) -> Vec<f64> {
    let d = ranges.len();
    let (j, kind) = if saltelli {
        (i / (d as u64 + 2), (i % (d as u64 + 2)) as usize)
    } else {
        (i, 0)
    };
    let u = sobol_point(directions, j + 1);
    let scale = |k: usize, x: f64| {
        let (lo, hi) = ranges[k];
        lo + (hi - lo) * x
    };
    (0..d)
        .map(|k| {
            let from_b = match kind {
                0 => false,
                1 => true,
                m => m - 2 == k,
            };
            scale(k, if from_b && saltelli { u[d + k] } else { u[k] })
        })
        .collect()
}

/// Direction numbers v_k (k = 0…31, as 32-bit fractions) of the first `dims` Sobol
/// dimensions, from Joe & Kuo's new-joe-kuo-6 initialisation (the `sobol` crate's table).
fn sobol_directions(dims: usize) -> Result<Vec<[u32; 32]>, String> {
    use sobol::params::JoeKuoD6;
    use sobol::SobolParams;
    let params = JoeKuoD6::minimal();
    if dims > params.max_dims() {
        return Err(format!(
            "design.sobol: {dims} dimensions, more than the {} available",
            params.max_dims()
        ));
    }
    let mut out = Vec::with_capacity(dims);
    // Dimension 1: v_k = 2^(31−k) (the van der Corput sequence).
    out.push(std::array::from_fn(|k| 1u32 << (31 - k)));
    for d in 1..dims {
        // The table is indexed by one-based dimension.
        let p = params.get_dim(d + 1);
        let s = p.s();
        let mut v = [0u32; 32];
        for k in 0..32 {
            v[k] = if k < s {
                p.m(k) << (31 - k)
            } else {
                // v_k = v_{k−s} ⊕ (v_{k−s} >> s) ⊕ ⊕_{j=1}^{s−1} a_j·v_{k−j}
                let mut x = v[k - s] ^ (v[k - s] >> s);
                for j in 1..s {
                    if p.coefficient(s - 1 - j) == 1 {
                        x ^= v[k - j];
                    }
                }
                x
            };
        }
        out.push(v);
    }
    Ok(out)
}

/// The Sobol point of index `j` (j ≥ 1; j = 0 is the origin), from the Gray code of j:
/// x = ⊕ over the set bits k of gray(j) of v_k.
fn sobol_point(directions: &[[u32; 32]], j: u64) -> Vec<f64> {
    let g = j ^ (j >> 1);
    directions
        .iter()
        .map(|v| {
            let mut x = 0u32;
            for (k, vk) in v.iter().enumerate() {
                if (g >> k) & 1 == 1 {
                    x ^= vk;
                }
            }
            x as f64 / 4_294_967_296.0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::tests::{plan, HEAD};
    use super::*;

    #[test]
    fn sobol_matches_the_known_first_points() {
        // The first points of the 2-D Sobol sequence (origin skipped): (0.5, 0.5),
        // (0.75, 0.25), (0.25, 0.75), (0.375, 0.375), (0.875, 0.875).
        let dirs = sobol_directions(2).unwrap();
        let want = [
            [0.5, 0.5],
            [0.75, 0.25],
            [0.25, 0.75],
            [0.375, 0.375],
            [0.875, 0.875],
        ];
        for (j, w) in want.iter().enumerate() {
            assert_eq!(
                sobol_point(&dirs, j as u64 + 1),
                w.to_vec(),
                "point {}",
                j + 1
            );
        }
        // Every 2^m points of one dimension fill the 2^m dyadic intervals once.
        let dirs = sobol_directions(6).unwrap();
        for d in 0..6 {
            let mut cells: Vec<usize> = (0..64u64)
                .map(|j| (sobol_point(&dirs, j)[d] * 64.0) as usize)
                .collect();
            cells.sort();
            assert_eq!(cells, (0..64).collect::<Vec<_>>(), "dimension {d}");
        }
    }

    #[test]
    fn sobol_random_access_equals_the_gray_code_iteration() {
        // The `sobol` crate's iterator (Antonov–Saleev recursion) against our direct form.
        use sobol::params::JoeKuoD6;
        let params = JoeKuoD6::minimal();
        let dims = 12;
        let dirs = sobol_directions(dims).unwrap();
        for (j, x) in sobol::Sobol::<f64>::new(dims, &params)
            .take(5000)
            .enumerate()
        {
            let ours = sobol_point(&dirs, j as u64);
            for d in 0..dims {
                assert!(
                    (ours[d] - x[d]).abs() < 1e-9,
                    "point {j} dim {d}: {} vs {}",
                    ours[d],
                    x[d]
                );
            }
        }
    }

    #[test]
    fn saltelli_arrangement() {
        let p = plan(&format!(
            "{HEAD}design:\n  sobol:\n    samples: 8\n    saltelli: true\n    variables:\n      flywheel_inertia_kgm2: {{min: 0.1, max: 0.3}}\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap();
        assert_eq!(p.points, 8 * 4);
        for j in 0..8 {
            let a = p.point(4 * j);
            let b = p.point(4 * j + 1);
            let ab0 = p.point(4 * j + 2);
            let ab1 = p.point(4 * j + 3);
            assert_eq!(ab0, vec![b[0], a[1]]);
            assert_eq!(ab1, vec![a[0], b[1]]);
        }
    }

    #[test]
    fn whole_number_parameters_are_refused_naming_the_designs_that_take_them() {
        // Regression: an integer Sobol variable panicked in plan.
        let e = plan(&format!(
            "{HEAD}design:\n  sobol:\n    samples: 8\n    variables:\n      pinion_teeth: {{min: 9, max: 11}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("design variable `pinion_teeth`") && e.contains("full_factorial"),
            "{e}"
        );
        let e = plan(&format!(
            "{HEAD}design:\n  sobol:\n    samples: 2147483648\n    variables:\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("design.sobol.samples: 2147483648 not allowed"),
            "{e}"
        );
    }
}
