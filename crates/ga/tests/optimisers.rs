//! `PaperGa` and `Nsga2` on textbook problems, and their contracts: determinism, elitism,
//! bounds, stopping, infeasible candidates, errors.

use std::convert::Infallible;

use drivesweep_ga::test_problems::{Rastrigin, Sphere, Zdt1};
use drivesweep_ga::{
    hypervolume_2d, GaError, MutationParents, Nsga2, Origin, PaperGa, Problem, StopReason,
};

// ---------------------------------------------------------------- convergence

/// Sphere, 4-D in [-5, 5]: population 20, 300 generations (5 701 evaluations). Measured over
/// seeds 0..20: all below 1e-6, the worst 1.9e-8.
#[test]
fn paper_ga_minimises_the_4d_sphere() {
    for seed in 0..5 {
        let ga = PaperGa {
            max_generations: 300,
            stall_generations: None,
            seed,
            ..PaperGa::default()
        };
        let result = ga
            .run(&mut Sphere {
                dimension: 4,
                bound: 5.0,
            })
            .unwrap();
        assert!(
            result.best_fitness < 1e-6,
            "seed {seed}: {}",
            result.best_fitness
        );
        assert!(result.best.variables.iter().all(|x| x.abs() < 1e-3));
        assert_eq!(result.evaluations, 20 + 299 * 19);
    }
}

/// Rastrigin, 4-D in [-5.12, 5.12] (a local minimum at every integer point, the nearest at
/// f ≈ 0.995): population 20, 500 generations (9 501 evaluations). Measured over seeds 0..20:
/// all reach the global basin with f below 1e-6, the worst 4.1e-8.
#[test]
fn paper_ga_finds_the_global_minimum_of_4d_rastrigin() {
    for seed in 0..10 {
        let ga = PaperGa {
            max_generations: 500,
            stall_generations: None,
            seed,
            ..PaperGa::default()
        };
        let result = ga.run(&mut Rastrigin { dimension: 4 }).unwrap();
        assert!(
            result.best_fitness < 1e-6,
            "seed {seed}: {}",
            result.best_fitness
        );
        assert!(result.best.variables.iter().all(|x| x.abs() < 1e-3));
    }
}

/// ZDT1, 30 variables: population 200, 250 generations (50 000 evaluations). Measured over
/// seeds 0..5: hypervolume 0.6632–0.6633 w.r.t. (1, 1), 0.50–0.52 % below the true 2/3. (With
/// population 100 the best any 100 points can reach is 0.6622, 0.67 % below; 250 generations
/// gave 0.6583–0.6595.)
#[test]
fn nsga2_approximates_the_zdt1_front() {
    for seed in 0..2 {
        let nsga2 = Nsga2 {
            population: 200,
            max_generations: 250,
            seed,
            ..Nsga2::default()
        };
        let result = nsga2.run(&mut Zdt1::default()).unwrap();
        let front: Vec<&[f64]> = result
            .pareto_front
            .iter()
            .map(|p| p.objectives.as_slice())
            .collect();
        let hv = hypervolume_2d(&front, [1.0, 1.0]).unwrap();
        let true_hv = 2.0 / 3.0;
        assert!(
            (true_hv - hv) / true_hv < 0.01,
            "seed {seed}: hypervolume {hv}"
        );
        // Every front member lies near f2 = 1 - sqrt(f1), i.e. g close to 1.
        for p in &result.pareto_front {
            let [f1, f2] = [p.objectives[0], p.objectives[1]];
            assert!((f2 - (1.0 - f1.sqrt())).abs() < 0.02, "({f1}, {f2})");
        }
        assert_eq!(result.generations, 250);
        assert_eq!(result.evaluations, 250 * 200);
    }
}

// ---------------------------------------------------------------- determinism

#[test]
fn paper_ga_same_seed_same_history_different_seed_different() {
    let run = |seed| {
        PaperGa {
            max_generations: 40,
            seed,
            ..PaperGa::default()
        }
        .run(&mut Rastrigin { dimension: 4 })
        .unwrap()
    };
    let (a, b, c) = (run(7), run(7), run(8));
    assert_eq!(a, b);
    assert_eq!(bits_paper(&a), bits_paper(&b));
    assert_ne!(bits_paper(&a), bits_paper(&c));
}

#[test]
fn nsga2_same_seed_same_history_different_seed_different() {
    let run = |seed| {
        Nsga2 {
            population: 40,
            max_generations: 20,
            seed,
            ..Nsga2::default()
        }
        .run(&mut Zdt1::default())
        .unwrap()
    };
    let (a, b, c) = (run(3), run(3), run(4));
    assert_eq!(a, b);
    assert_eq!(bits_nsga2(&a), bits_nsga2(&b));
    assert_ne!(bits_nsga2(&a), bits_nsga2(&c));
}

fn bits_paper(r: &drivesweep_ga::PaperGaResult) -> Vec<u64> {
    r.history
        .iter()
        .flat_map(|g| &g.candidates)
        .flat_map(|c| c.variables.iter().chain(&c.objectives))
        .map(|x| x.to_bits())
        .collect()
}

fn bits_nsga2(r: &drivesweep_ga::Nsga2Result) -> Vec<u64> {
    r.history
        .iter()
        .flat_map(|g| &g.candidates)
        .flat_map(|c| c.variables.iter().chain(&c.objectives))
        .map(|x| x.to_bits())
        .collect()
}

// ---------------------------------------------------------------- elitism, records

#[test]
fn paper_ga_best_fitness_never_gets_worse_and_the_elite_is_the_previous_best() {
    for parents in [MutationParents::Tournament, MutationParents::Worst] {
        for seed in 0..5 {
            let result = PaperGa {
                max_generations: 100,
                stall_generations: None,
                mutation_parents: parents,
                seed,
                ..PaperGa::default()
            }
            .run(&mut Rastrigin { dimension: 2 })
            .unwrap();
            for w in result.history.windows(2) {
                assert!(w[1].best_fitness <= w[0].best_fitness);
                let elite = &w[1].candidates[0];
                assert_eq!(elite.origin, Origin::Elite);
                assert_eq!(elite.variables, w[0].candidates[w[0].best_index].variables);
            }
            let last = result.history.last().unwrap();
            assert_eq!(result.best_fitness, last.best_fitness);
            assert_eq!(
                result.history[result.best_generation].best_fitness,
                result.best_fitness
            );
        }
    }
}

#[test]
fn paper_ga_records_are_complete_and_the_observer_sees_each_generation() {
    let mut seen = Vec::new();
    let mut problem = BatchLog {
        inner: Rastrigin { dimension: 3 },
        batch_sizes: Vec::new(),
    };
    let ga = PaperGa {
        max_generations: 12,
        stall_generations: None,
        ..PaperGa::default()
    };
    let result = ga
        .run_with_observer(&mut problem, |g| seen.push(g.clone()))
        .unwrap();
    assert_eq!(seen, result.history);
    assert_eq!(result.generations, 12);
    assert_eq!(result.stop_reason, StopReason::GenerationLimit);
    // One batch per generation: the initial 20, then 19 (the elite is not re-evaluated).
    assert_eq!(problem.batch_sizes[0], 20);
    assert!(problem.batch_sizes[1..].iter().all(|&n| n == 19));
    assert_eq!(problem.batch_sizes.len(), 12);
    for (g, record) in result.history.iter().enumerate() {
        assert_eq!(record.generation, g);
        assert_eq!(record.candidates.len(), 20);
        let fitness: Vec<f64> = record.candidates.iter().map(|c| c.fitness).collect();
        let min = fitness.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(record.best_fitness, min);
        let mean = fitness.iter().sum::<f64>() / 20.0;
        assert!((record.mean_fitness - mean).abs() < 1e-12 * mean.abs().max(1.0));
        for c in &record.candidates {
            assert_eq!(c.fitness, c.objectives[0]);
        }
        let count = |o| record.candidates.iter().filter(|c| c.origin == o).count();
        if g == 0 {
            assert_eq!(count(Origin::Initial), 20);
        } else {
            assert_eq!(
                (
                    count(Origin::Elite),
                    count(Origin::Crossover),
                    count(Origin::Mutated)
                ),
                (1, 13, 6)
            );
        }
    }
}

#[test]
fn nsga2_records_rank_and_crowding_of_each_generation() {
    let mut calls = 0;
    let result = Nsga2 {
        population: 30,
        max_generations: 15,
        ..Nsga2::default()
    }
    .run_with_observer(&mut Zdt1 { dimension: 5 }, |_| calls += 1)
    .unwrap();
    assert_eq!(calls, 15);
    for (g, record) in result.history.iter().enumerate() {
        assert_eq!(record.generation, g);
        assert_eq!(record.candidates.len(), 30);
        let objectives: Vec<&[f64]> = record
            .candidates
            .iter()
            .map(|c| c.objectives.as_slice())
            .collect();
        let fronts = drivesweep_ga::non_dominated_sort(&objectives).unwrap();
        for (rank, front) in fronts.iter().enumerate() {
            let members: Vec<&[f64]> = front.iter().map(|&i| objectives[i]).collect();
            let crowding = drivesweep_ga::crowding_distance(&members).unwrap();
            for (&i, d) in front.iter().zip(crowding) {
                assert_eq!(record.candidates[i].rank, rank);
                assert_eq!(record.candidates[i].crowding, d);
            }
        }
    }
    let last = result.history.last().unwrap();
    let n_front = last.candidates.iter().filter(|c| c.rank == 0).count();
    assert_eq!(result.pareto_front.len(), n_front);
}

// ---------------------------------------------------------------- bounds

/// Two objectives pulling every variable to opposite bounds, on intervals of very different
/// widths and offsets: the operators are pushed against the bounds all the time.
struct AgainstTheBounds;

const BOUNDS: [(f64, f64); 4] = [(1.0, 2.0), (-3.0, -1.0), (0.0, 1e-3), (100.0, 1000.0)];

impl Problem for AgainstTheBounds {
    type Error = Infallible;
    fn bounds(&self) -> Vec<(f64, f64)> {
        BOUNDS.to_vec()
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Infallible> {
        Ok(candidates
            .iter()
            .map(|x| {
                let s: f64 = x
                    .iter()
                    .zip(BOUNDS)
                    .map(|(v, (lo, hi))| (v - lo) / (hi - lo))
                    .sum();
                vec![s, 4.0 - s.sqrt()]
            })
            .collect())
    }
}

fn inside(x: &[f64]) -> bool {
    x.len() == 4
        && x.iter()
            .zip(BOUNDS)
            .all(|(v, (lo, hi))| *v >= lo && *v <= hi)
}

#[test]
fn every_candidate_respects_the_bounds() {
    for parents in [MutationParents::Tournament, MutationParents::Worst] {
        let result = PaperGa {
            max_generations: 200,
            stall_generations: None,
            mutation_parents: parents,
            mutation_probability: Some(1.0),
            ..PaperGa::default()
        }
        .run(&mut AgainstTheBounds)
        .unwrap();
        for g in &result.history {
            assert!(g.candidates.iter().all(|c| inside(&c.variables)));
        }
        // It pushed to the lower bounds.
        assert!(result.best_fitness < 1e-3, "{}", result.best_fitness);
    }
    let result = Nsga2 {
        population: 40,
        max_generations: 100,
        mutation_probability: Some(1.0),
        crossover_probability: 1.0,
        ..Nsga2::default()
    }
    .run(&mut AgainstTheBounds)
    .unwrap();
    for g in &result.history {
        assert!(g.candidates.iter().all(|c| inside(&c.variables)));
    }
}

// ---------------------------------------------------------------- stopping

/// Every candidate scores the same: the best never improves after generation 0.
struct Flat;

impl Problem for Flat {
    type Error = Infallible;
    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(0.0, 1.0); 2]
    }
    fn n_objectives(&self) -> usize {
        1
    }
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Infallible> {
        Ok(vec![vec![1.0]; candidates.len()])
    }
}

/// A sphere lifted far above zero: every improvement the GA finds is below 1e-8 relative.
struct LiftedSphere;

impl Problem for LiftedSphere {
    type Error = Infallible;
    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(-1.0, 1.0); 3]
    }
    fn n_objectives(&self) -> usize {
        1
    }
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Infallible> {
        Ok(candidates
            .iter()
            .map(|x| vec![1.0e8 + x.iter().map(|v| v * v).sum::<f64>()])
            .collect())
    }
}

#[test]
fn stall_tolerance_ignores_improvements_below_it() {
    let run = |stall_tolerance: f64| {
        PaperGa {
            max_generations: 200,
            stall_generations: Some(10),
            stall_tolerance,
            ..PaperGa::default()
        }
        .run(&mut LiftedSphere)
        .unwrap()
    };
    // Strict: the GA keeps improving the sphere in the last digits and runs long.
    let strict = run(0.0);
    assert!(strict.best_generation > 10, "{}", strict.best_generation);
    // 1e-6 relative: no improvement counts (|x|² ≤ 3 is 3e-8 of the fitness), so the run
    // stops 10 generations after generation 0 ...
    let tolerant = run(1.0e-6);
    assert_eq!(tolerant.stop_reason, StopReason::Stall);
    assert_eq!(tolerant.generations, 11);
    // ... and still reports the best it found, which improved on generation 0.
    let best_of_history = tolerant
        .history
        .iter()
        .map(|g| g.best_fitness)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(tolerant.best_fitness, best_of_history);
    assert!(tolerant.best_fitness < tolerant.history[0].best_fitness);
    // Same seed: the two runs agree on every generation the tolerant one made.
    for (a, b) in tolerant.history.iter().zip(&strict.history) {
        assert_eq!(a.best_fitness, b.best_fitness);
    }
    // A negative or non-finite tolerance is a clear error.
    for bad in [-1.0e-3, f64::NAN, f64::INFINITY] {
        let e = PaperGa {
            stall_tolerance: bad,
            ..PaperGa::default()
        }
        .run(&mut LiftedSphere)
        .unwrap_err();
        assert!(e.to_string().contains("stall_tolerance"), "{e}");
    }
}

#[test]
fn paper_ga_stops_when_the_best_stalls() {
    let result = PaperGa {
        max_generations: 100,
        stall_generations: Some(5),
        ..PaperGa::default()
    }
    .run(&mut Flat)
    .unwrap();
    assert_eq!(result.stop_reason, StopReason::Stall);
    assert_eq!(result.best_generation, 0);
    // Generations 1..=5 did not improve on generation 0.
    assert_eq!(result.generations, 6);
    assert_eq!(result.history.len(), 6);

    // A problem that keeps improving runs to the generation limit.
    let result = PaperGa {
        max_generations: 30,
        stall_generations: Some(25),
        ..PaperGa::default()
    }
    .run(&mut Sphere {
        dimension: 4,
        bound: 5.0,
    })
    .unwrap();
    assert_eq!(result.stop_reason, StopReason::GenerationLimit);
    assert_eq!(result.generations, 30);

    // With one generation allowed, only the initial population is evaluated.
    let result = PaperGa {
        max_generations: 1,
        ..PaperGa::default()
    }
    .run(&mut Flat)
    .unwrap();
    assert_eq!(
        (result.generations, result.evaluations, result.stop_reason),
        (1, 20, StopReason::GenerationLimit)
    );
}

// ---------------------------------------------------------------- infeasible candidates

/// Sphere around (0.5, 0.5), but every candidate with x0 > 0.3 "diverges" (NaN).
struct HalfFailing;

impl Problem for HalfFailing {
    type Error = Infallible;
    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(0.0, 1.0); 2]
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Infallible> {
        Ok(candidates
            .iter()
            .map(|x| {
                if x[0] > 0.3 {
                    vec![f64::NAN, f64::NAN]
                } else {
                    let f = (x[0] - 0.5).powi(2) + (x[1] - 0.5).powi(2);
                    vec![f, -f]
                }
            })
            .collect())
    }
}

#[test]
fn failed_candidates_rank_worst() {
    let result = PaperGa {
        max_generations: 60,
        ..PaperGa::default()
    }
    .run(&mut HalfFailing)
    .unwrap();
    assert!(result.best_fitness.is_finite());
    assert!(result.best.variables[0] <= 0.3);
    // The constrained optimum (0.3, 0.5) with f = 0.04.
    assert!(result.best_fitness < 0.04 + 1e-3, "{}", result.best_fitness);
    for g in &result.history {
        for c in &g.candidates {
            if c.objectives[0].is_nan() {
                assert_eq!(c.fitness, f64::INFINITY);
            }
        }
        assert!(g.mean_fitness.is_finite());
    }

    let result = Nsga2 {
        population: 20,
        max_generations: 10,
        ..Nsga2::default()
    }
    .run(&mut HalfFailing)
    .unwrap();
    assert!(!result.pareto_front.is_empty());
    assert!(result
        .pareto_front
        .iter()
        .all(|p| p.objectives.iter().all(|v| v.is_finite())));
    for g in &result.history {
        let worst_feasible = g
            .candidates
            .iter()
            .filter(|c| c.objectives[0].is_finite())
            .map(|c| c.rank)
            .max()
            .unwrap_or(0);
        for c in g.candidates.iter().filter(|c| c.objectives[0].is_nan()) {
            assert!(c.rank > worst_feasible);
        }
    }
}

// ---------------------------------------------------------------- errors

/// A configurable misbehaving problem.
struct Bad {
    bounds: Vec<(f64, f64)>,
    n_objectives: usize,
    /// Objective-vector length returned (may differ from `n_objectives`).
    returned_length: usize,
    /// Drop the last vector of each batch.
    drop_one: bool,
    /// Fail on this call (0 = first).
    fail_on_call: Option<usize>,
    calls: usize,
}

impl Default for Bad {
    fn default() -> Self {
        Self {
            bounds: vec![(0.0, 1.0); 2],
            n_objectives: 1,
            returned_length: 1,
            drop_one: false,
            fail_on_call: None,
            calls: 0,
        }
    }
}

#[derive(Debug)]
struct Crash;

impl std::fmt::Display for Crash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the solver crashed")
    }
}

impl std::error::Error for Crash {}

impl Problem for Bad {
    type Error = Crash;
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn n_objectives(&self) -> usize {
        self.n_objectives
    }
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Crash> {
        let call = self.calls;
        self.calls += 1;
        if self.fail_on_call == Some(call) {
            return Err(Crash);
        }
        let mut out = vec![vec![0.5; self.returned_length]; candidates.len()];
        if self.drop_one {
            out.pop();
        }
        Ok(out)
    }
}

fn both(problem: impl Fn() -> Bad) -> (GaError, GaError) {
    let ga = PaperGa::default().run(&mut problem()).unwrap_err();
    let nsga2 = Nsga2::default().run(&mut problem()).unwrap_err();
    (ga, nsga2)
}

#[test]
fn bad_problems_are_errors_not_panics() {
    let (a, b) = both(|| Bad {
        bounds: vec![(0.0, 1.0), (2.0, 2.0)],
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(matches!(e, GaError::InvalidBounds { index: 1, .. }), "{e}");
    }
    let (a, b) = both(|| Bad {
        bounds: vec![(f64::NAN, 1.0)],
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(matches!(e, GaError::InvalidBounds { index: 0, .. }), "{e}");
    }
    let (a, b) = both(|| Bad {
        bounds: vec![(3.0, 1.0), (0.0, f64::INFINITY)],
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(matches!(e, GaError::InvalidBounds { index: 0, .. }), "{e}");
    }
    let (a, b) = both(|| Bad {
        bounds: vec![],
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(matches!(e, GaError::NoVariables), "{e}");
    }
    let (a, b) = both(|| Bad {
        n_objectives: 0,
        returned_length: 0,
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(matches!(e, GaError::NoObjectives), "{e}");
    }
    let (a, b) = both(|| Bad {
        n_objectives: 2,
        returned_length: 1,
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(
            matches!(
                e,
                GaError::ObjectiveLength {
                    index: 0,
                    expected: 2,
                    found: 1
                }
            ),
            "{e}"
        );
    }
    let (a, b) = both(|| Bad {
        drop_one: true,
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(matches!(e, GaError::BatchSizeMismatch { .. }), "{e}");
    }
    let (a, b) = both(|| Bad {
        fail_on_call: Some(1),
        ..Bad::default()
    });
    for e in [a, b] {
        assert!(
            matches!(e, GaError::Evaluation { generation: 1, .. }),
            "{e}"
        );
        let source = std::error::Error::source(&e).unwrap();
        assert_eq!(source.to_string(), "the solver crashed");
    }
}

#[test]
fn bad_configurations_are_errors_before_any_evaluation() {
    let check = |ga: PaperGa, name_part: &str| {
        let mut problem = Bad::default();
        let e = ga.run(&mut problem).unwrap_err();
        assert_eq!(problem.calls, 0, "{e}");
        assert!(e.to_string().contains(name_part), "{e}");
    };
    let base = PaperGa::default();
    check(
        PaperGa {
            population: 3,
            ..base.clone()
        },
        "population size 3",
    );
    check(
        PaperGa {
            max_generations: 0,
            ..base.clone()
        },
        "max_generations",
    );
    check(
        PaperGa {
            stall_generations: Some(0),
            ..base.clone()
        },
        "stall_generations",
    );
    check(
        PaperGa {
            elite_count: 10,
            mutated_count: 9,
            ..base.clone()
        },
        "elite_count + mutated_count",
    );
    check(
        PaperGa {
            crossover_eta: -1.0,
            ..base.clone()
        },
        "crossover_eta",
    );
    check(
        PaperGa {
            mutation_eta: f64::NAN,
            ..base.clone()
        },
        "mutation_eta",
    );
    check(
        PaperGa {
            crossover_probability: 1.5,
            ..base.clone()
        },
        "crossover_probability",
    );
    check(
        PaperGa {
            mutation_probability: Some(-0.1),
            ..base.clone()
        },
        "mutation_probability",
    );

    let mut problem = Bad::default();
    let e = Nsga2 {
        population: 2,
        ..Nsga2::default()
    }
    .run(&mut problem)
    .unwrap_err();
    assert!(matches!(
        e,
        GaError::PopulationTooSmall {
            population: 2,
            minimum: 4
        }
    ));
    let e = Nsga2 {
        crossover_probability: f64::NAN,
        ..Nsga2::default()
    }
    .run(&mut problem)
    .unwrap_err();
    assert!(e.to_string().contains("crossover_probability"), "{e}");
    assert_eq!(problem.calls, 0);
}

#[test]
fn smallest_population_and_odd_sizes_work() {
    let result = PaperGa {
        population: 4,
        elite_count: 1,
        mutated_count: 1,
        max_generations: 20,
        ..PaperGa::default()
    }
    .run(&mut Rastrigin { dimension: 2 })
    .unwrap();
    assert!(result.history.iter().all(|g| g.candidates.len() == 4));
    let result = PaperGa {
        population: 7,
        elite_count: 0,
        mutated_count: 2,
        max_generations: 20,
        ..PaperGa::default()
    }
    .run(&mut Rastrigin { dimension: 2 })
    .unwrap();
    assert!(result.history.iter().all(|g| g.candidates.len() == 7));
    let result = Nsga2 {
        population: 5,
        max_generations: 20,
        ..Nsga2::default()
    }
    .run(&mut Zdt1 { dimension: 3 })
    .unwrap();
    assert!(result.history.iter().all(|g| g.candidates.len() == 5));
    assert_eq!(result.evaluations, 5 * 20);
}

// ---------------------------------------------------------------- helpers

/// Wraps a problem and logs the size of each batch.
struct BatchLog<P> {
    inner: P,
    batch_sizes: Vec<usize>,
}

impl<P: Problem> Problem for BatchLog<P> {
    type Error = P::Error;
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.inner.bounds()
    }
    fn n_objectives(&self) -> usize {
        self.inner.n_objectives()
    }
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Self::Error> {
        self.batch_sizes.push(candidates.len());
        self.inner.evaluate(candidates)
    }
}
