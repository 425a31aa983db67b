//! Pareto helpers: dominance, fast non-dominated sorting and crowding distance (Deb et al.,
//! *A fast and elitist multiobjective genetic algorithm: NSGA-II*, IEEE TEVC 6(2), 2002), and the
//! two-objective hypervolume.
//!
//! All objectives are minimised. An objective vector with a non-finite component (NaN or ±∞)
//! is *infeasible*: it dominates nothing, is dominated by every feasible vector, and all
//! infeasible vectors share the last front.

use std::cmp::Ordering;

use crate::GaError;

/// Whether every component of `v` is finite.
pub(crate) fn is_feasible(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Whether `a` Pareto-dominates `b` (both feasible, same length): no component of `a` is larger
/// and at least one is smaller. Equal vectors do not dominate each other.
pub(crate) fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut strictly_better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        if x < y {
            strictly_better = true;
        }
    }
    strictly_better
}

/// Checks that every vector has the length of the first; returns that length (0 if empty).
fn common_length<P: AsRef<[f64]>>(objectives: &[P]) -> Result<usize, GaError> {
    let Some(first) = objectives.first() else {
        return Ok(0);
    };
    let expected = first.as_ref().len();
    for (index, v) in objectives.iter().enumerate() {
        let found = v.as_ref().len();
        if found != expected {
            return Err(GaError::ObjectiveLength {
                index,
                expected,
                found,
            });
        }
    }
    Ok(expected)
}

/// Fast non-dominated sort (Deb et al. 2002, Sec. III-A) of objective vectors (minimised).
///
/// Returns the fronts, best first, each a list of indices into `objectives` in increasing
/// order; every index appears in exactly one front. Front 0 holds the vectors no other vector
/// dominates, front 1 those dominated only by front 0, and so on. Equal vectors (duplicates)
/// share a front. Infeasible vectors (any non-finite component) form one last front of their
/// own. An empty input gives no fronts.
///
/// # Errors
/// [`GaError::ObjectiveLength`] if the vectors do not all have the same length.
pub fn non_dominated_sort<P: AsRef<[f64]>>(objectives: &[P]) -> Result<Vec<Vec<usize>>, GaError> {
    common_length(objectives)?;
    let n = objectives.len();
    let feasible: Vec<usize> = (0..n)
        .filter(|&i| is_feasible(objectives[i].as_ref()))
        .collect();
    let infeasible: Vec<usize> = (0..n)
        .filter(|&i| !is_feasible(objectives[i].as_ref()))
        .collect();

    // dominated[p]: positions (into `feasible`) that p dominates; count[p]: how many dominate p.
    let m = feasible.len();
    let mut dominated: Vec<Vec<usize>> = vec![Vec::new(); m];
    let mut count = vec![0usize; m];
    for p in 0..m {
        for q in (p + 1)..m {
            let (a, b) = (
                objectives[feasible[p]].as_ref(),
                objectives[feasible[q]].as_ref(),
            );
            if dominates(a, b) {
                dominated[p].push(q);
                count[q] += 1;
            } else if dominates(b, a) {
                dominated[q].push(p);
                count[p] += 1;
            }
        }
    }
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    let mut current: Vec<usize> = (0..m).filter(|&p| count[p] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &p in &current {
            for &q in &dominated[p] {
                count[q] -= 1;
                if count[q] == 0 {
                    next.push(q);
                }
            }
        }
        let mut front: Vec<usize> = current.iter().map(|&p| feasible[p]).collect();
        front.sort_unstable();
        fronts.push(front);
        current = next;
    }
    if !infeasible.is_empty() {
        fronts.push(infeasible);
    }
    Ok(fronts)
}

/// Crowding distance (Deb et al. 2002, Sec. III-B) of the members of one front, in the order
/// given.
///
/// For each objective the front is sorted by that objective (ties by position); the two
/// extremes get `f64::INFINITY`, every other member adds the gap between its two neighbours
/// divided by the objective's range over the front. An objective whose range is zero or not
/// finite adds nothing. Fronts of one or two members are all `INFINITY`. Larger is less
/// crowded.
///
/// # Errors
/// [`GaError::ObjectiveLength`] if the vectors do not all have the same length.
pub fn crowding_distance<P: AsRef<[f64]>>(front: &[P]) -> Result<Vec<f64>, GaError> {
    let n_objectives = common_length(front)?;
    let n = front.len();
    if n <= 2 {
        return Ok(vec![f64::INFINITY; n]);
    }
    let mut distance = vec![0.0; n];
    let mut order: Vec<usize> = (0..n).collect();
    for m in 0..n_objectives {
        let value = |i: usize| front[i].as_ref()[m];
        order.sort_by(|&a, &b| value(a).total_cmp(&value(b)).then(a.cmp(&b)));
        let (first, last) = (order[0], order[n - 1]);
        distance[first] = f64::INFINITY;
        distance[last] = f64::INFINITY;
        let range = value(last) - value(first);
        if !(range.is_finite() && range > 0.0) {
            continue;
        }
        for k in 1..(n - 1) {
            let gap = (value(order[k + 1]) - value(order[k - 1])) / range;
            if gap.is_finite() {
                distance[order[k]] += gap;
            }
        }
    }
    Ok(distance)
}

/// Hypervolume (area) dominated by a set of two-objective points (minimised) and bounded by
/// `reference`: the area of the union of the rectangles `[x, reference[0]] × [y,
/// reference[1]]`. Points that do not strictly dominate the reference in both objectives, and
/// non-finite points, add nothing; dominated points and duplicates are allowed (they add
/// nothing either). For ZDT1 with reference (1, 1) the true front's value is 2/3.
///
/// # Errors
/// [`GaError::ObjectiveLength`] if a point does not have exactly 2 components;
/// [`GaError::InvalidParameter`] if the reference point is not finite.
pub fn hypervolume_2d<P: AsRef<[f64]>>(front: &[P], reference: [f64; 2]) -> Result<f64, GaError> {
    if !(reference[0].is_finite() && reference[1].is_finite()) {
        return Err(GaError::InvalidParameter {
            name: "reference",
            value: format!("{reference:?}"),
            allowed: "finite coordinates",
        });
    }
    let mut points = Vec::with_capacity(front.len());
    for (index, p) in front.iter().enumerate() {
        let p = p.as_ref();
        if p.len() != 2 {
            return Err(GaError::ObjectiveLength {
                index,
                expected: 2,
                found: p.len(),
            });
        }
        if is_feasible(p) && p[0] < reference[0] && p[1] < reference[1] {
            points.push([p[0], p[1]]);
        }
    }
    points.sort_by(|a, b| {
        a[0].partial_cmp(&b[0])
            .unwrap_or(Ordering::Equal)
            .then(a[1].partial_cmp(&b[1]).unwrap_or(Ordering::Equal))
    });
    // Sweep in increasing x: each point lower than all before it adds the strip between its y
    // and the lowest y so far, from its x to the reference.
    let mut area = 0.0;
    let mut lowest = reference[1];
    for [x, y] in points {
        if y < lowest {
            area += (reference[0] - x) * (lowest - y);
            lowest = y;
        }
    }
    Ok(area)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominance_is_strict() {
        assert!(dominates(&[1.0, 2.0], &[1.0, 3.0]));
        assert!(!dominates(&[1.0, 2.0], &[1.0, 2.0]));
        assert!(!dominates(&[1.0, 4.0], &[2.0, 3.0]));
    }

    #[test]
    fn ragged_input_is_an_error_not_a_panic() {
        let ragged = vec![vec![1.0, 2.0], vec![1.0]];
        assert!(matches!(
            non_dominated_sort(&ragged),
            Err(GaError::ObjectiveLength {
                index: 1,
                expected: 2,
                found: 1
            })
        ));
        assert!(crowding_distance(&ragged).is_err());
        assert!(hypervolume_2d(&[vec![0.5]], [1.0, 1.0]).is_err());
        assert!(hypervolume_2d(&[vec![0.5, 0.5]], [f64::NAN, 1.0]).is_err());
        assert!(non_dominated_sort::<Vec<f64>>(&[]).unwrap().is_empty());
    }
}
