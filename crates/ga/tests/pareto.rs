//! The Pareto helpers against hand-computed examples.

use drivesweep_ga::{crowding_distance, hypervolume_2d, non_dominated_sort, GaError};

const INF: f64 = f64::INFINITY;

#[test]
fn non_dominated_sort_matches_hand_built_fronts_with_duplicates_and_infeasibles() {
    let objectives = vec![
        vec![1.0, 5.0],      // 0 A: front 0
        vec![2.0, 3.0],      // 1 B: front 0
        vec![4.0, 1.0],      // 2 C: front 0
        vec![2.0, 5.0],      // 3 D: dominated by A and B -> front 1
        vec![3.0, 4.0],      // 4 E: dominated by B -> front 1
        vec![4.0, 4.0],      // 5 F: dominated by E (and B, C) -> front 2
        vec![2.0, 3.0],      // 6 B duplicate: ties with B, front 0
        vec![5.0, 5.0],      // 7 G: dominated by F -> front 3
        vec![f64::NAN, 0.0], // 8 infeasible -> last front
        vec![0.0, INF],      // 9 infeasible -> last front
    ];
    let fronts = non_dominated_sort(&objectives).unwrap();
    assert_eq!(
        fronts,
        vec![vec![0, 1, 2, 6], vec![3, 4], vec![5], vec![7], vec![8, 9]]
    );
}

#[test]
fn non_dominated_sort_of_one_objective_groups_ties() {
    let objectives = [[3.0], [1.0], [2.0], [1.0], [3.0]];
    let fronts = non_dominated_sort(&objectives).unwrap();
    assert_eq!(fronts, vec![vec![1, 3], vec![2], vec![0, 4]]);
}

#[test]
fn non_dominated_sort_of_identical_points_is_one_front() {
    let objectives = vec![vec![1.0, 1.0]; 4];
    assert_eq!(
        non_dominated_sort(&objectives).unwrap(),
        vec![vec![0, 1, 2, 3]]
    );
}

#[test]
fn crowding_distance_matches_hand_computation() {
    // Sorted by f1: (0,10) (1,6) (3,2) (4,0); f1 range 4, f2 range 10.
    // (1,6): f1 gap (3 - 0)/4 = 0.75, f2 gap (10 - 2)/10 = 0.8 -> 1.55.
    // (3,2): f1 gap (4 - 1)/4 = 0.75, f2 gap (6 - 0)/10 = 0.6 -> 1.35.
    let front = [[3.0, 2.0], [0.0, 10.0], [4.0, 0.0], [1.0, 6.0]];
    let d = crowding_distance(&front).unwrap();
    assert_eq!(d[1], INF);
    assert_eq!(d[2], INF);
    assert!((d[0] - 1.35).abs() < 1e-12, "{d:?}");
    assert!((d[3] - 1.55).abs() < 1e-12, "{d:?}");
}

#[test]
fn crowding_distance_small_fronts_and_zero_range() {
    assert_eq!(
        crowding_distance(&[[1.0, 2.0], [2.0, 1.0]]).unwrap(),
        vec![INF, INF]
    );
    assert!(crowding_distance::<[f64; 2]>(&[]).unwrap().is_empty());
    // f2 has zero range and adds nothing; f1 gives the middle (3 - 1)/(3 - 1) = 1.
    let d = crowding_distance(&[[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]).unwrap();
    assert_eq!(d, vec![INF, 1.0, INF]);
}

#[test]
fn hypervolume_2d_matches_hand_computation() {
    // Staircase (1,3) (2,2) (3,1) under reference (4,4): 3·1 + 2·1 + 1·1 = 6.
    let front = [[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]];
    assert_eq!(hypervolume_2d(&front, [4.0, 4.0]).unwrap(), 6.0);
    // Dominated points, duplicates, points not strictly inside the reference box and
    // non-finite points add nothing.
    let noisy = [
        [3.0, 3.0],
        [2.0, 2.0],
        [1.0, 3.0],
        [5.0, 0.0],
        [0.0, 4.0],
        [3.0, 1.0],
        [f64::NAN, 0.0],
        [2.0, 2.0],
    ];
    assert_eq!(hypervolume_2d(&noisy, [4.0, 4.0]).unwrap(), 6.0);
    assert_eq!(hypervolume_2d::<[f64; 2]>(&[], [1.0, 1.0]).unwrap(), 0.0);
    // One point: a rectangle.
    assert_eq!(
        hypervolume_2d(&[vec![0.25, 0.5]], [1.0, 1.0]).unwrap(),
        0.375
    );
}

#[test]
fn hypervolume_of_a_dense_zdt1_front_approaches_two_thirds() {
    // f2 = 1 - sqrt(f1): the area above the curve inside the unit square is 2/3.
    let n = 100_000;
    let front: Vec<[f64; 2]> = (0..=n)
        .map(|i| {
            let f1 = i as f64 / n as f64;
            [f1, 1.0 - f1.sqrt()]
        })
        .collect();
    let hv = hypervolume_2d(&front, [1.0, 1.0]).unwrap();
    assert!((hv - 2.0 / 3.0).abs() < 1e-4, "{hv}");
}

#[test]
fn helpers_reject_ragged_input() {
    let ragged = vec![vec![1.0, 2.0], vec![1.0, 2.0, 3.0]];
    assert!(matches!(
        non_dominated_sort(&ragged),
        Err(GaError::ObjectiveLength { index: 1, .. })
    ));
    assert!(matches!(
        crowding_distance(&ragged),
        Err(GaError::ObjectiveLength { index: 1, .. })
    ));
    assert!(matches!(
        hypervolume_2d(&ragged, [1.0, 1.0]),
        Err(GaError::ObjectiveLength { index: 1, .. })
    ));
}
