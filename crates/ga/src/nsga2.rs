//! [`Nsga2`]: the elitist multi-objective GA of Deb, Pratap, Agarwal & Meyarivan, *A fast and
//! elitist multiobjective genetic algorithm: NSGA-II*, IEEE TEVC 6(2) 182–197, 2002.

use crate::config::{
    check_at_least_one, check_eta, check_population, check_probability, mutation_probability,
};
use crate::operators::{polynomial_mutation, random_candidate, sbx, GaRng};
use crate::pareto::{crowding_distance, is_feasible, non_dominated_sort};
use crate::problem::Shape;
use crate::{GaError, Problem};

/// NSGA-II, real-coded (all objectives minimised).
///
/// Each generation:
/// 1. **Mating**: `population` offspring, made in pairs; each parent is chosen by a *crowded
///    binary tournament* — two distinct members drawn uniformly, the lower non-domination rank
///    wins, then the larger crowding distance, then a fair coin. The pair is crossed by bounded
///    SBX (`crossover_eta`, `crossover_probability`) and each child mutated by bounded
///    polynomial mutation (`mutation_eta`, each variable with `mutation_probability`); an odd
///    last child is dropped.
/// 2. The offspring are evaluated as **one batch**.
/// 3. **Environmental selection (μ + λ)**: parents and offspring (parents first) are sorted into
///    non-dominated fronts ([`non_dominated_sort`]); whole fronts are kept while they fit, and
///    the front that does not fit is cut by descending crowding distance
///    ([`crowding_distance`], ties by position). Infeasible candidates (any non-finite
///    objective) form the last front.
/// 4. Rank and crowding are recomputed on the new population (they drive the next tournament
///    and are what the generation's record holds).
///
/// The run stops after `max_generations` generations (the initial population is generation
/// 0). Same seed and same problem: bitwise the same run.
#[derive(Debug, Clone, PartialEq)]
pub struct Nsga2 {
    /// Candidates per generation, and offspring per generation; at least 4. Default 100.
    pub population: usize,
    /// Number of generations, counting the initial population as generation 0; at least 1.
    /// Default 250.
    pub max_generations: usize,
    /// SBX distribution index η_c (≥ 0). Default 20 (Deb et al. 2002).
    pub crossover_eta: f64,
    /// Probability that a pair of parents is crossed (else copied). Default 0.9.
    pub crossover_probability: f64,
    /// Polynomial-mutation distribution index η_m (≥ 0). Default 20 (Deb et al. 2002).
    pub mutation_eta: f64,
    /// Probability that each variable of a child is mutated; `None` is 1 / (number of
    /// variables) (Deb et al. 2002). Default `None`.
    pub mutation_probability: Option<f64>,
    /// Seed of the ChaCha8 random stream. Default 0.
    pub seed: u64,
}

impl Default for Nsga2 {
    fn default() -> Self {
        Self {
            population: 100,
            max_generations: 250,
            crossover_eta: 20.0,
            crossover_probability: 0.9,
            mutation_eta: 20.0,
            mutation_probability: None,
            seed: 0,
        }
    }
}

/// One member of an [`Nsga2`] generation.
#[derive(Debug, Clone, PartialEq)]
pub struct RankedCandidate {
    /// Design variables, in the problem's units and order.
    pub variables: Vec<f64>,
    /// Objective vector returned by the problem.
    pub objectives: Vec<f64>,
    /// Non-domination rank within the generation: 0 is the generation's Pareto front.
    pub rank: usize,
    /// Crowding distance within its front (larger: less crowded; `INFINITY` at the extremes).
    pub crowding: f64,
}

/// Record of one [`Nsga2`] generation.
#[derive(Debug, Clone, PartialEq)]
pub struct Nsga2Generation {
    /// Generation index; 0 is the initial population.
    pub generation: usize,
    /// Every member of the population (the survivors of environmental selection).
    pub candidates: Vec<RankedCandidate>,
}

/// A member of the final Pareto front.
#[derive(Debug, Clone, PartialEq)]
pub struct ParetoPoint {
    /// Design variables.
    pub variables: Vec<f64>,
    /// Objective vector.
    pub objectives: Vec<f64>,
}

/// Outcome of an [`Nsga2`] run.
#[derive(Debug, Clone, PartialEq)]
pub struct Nsga2Result {
    /// Every generation, in order (`history[g].generation == g`).
    pub history: Vec<Nsga2Generation>,
    /// The feasible rank-0 members of the last generation, in population order (duplicates
    /// kept). Empty if no candidate was feasible.
    pub pareto_front: Vec<ParetoPoint>,
    /// Number of generations run (`history.len()`).
    pub generations: usize,
    /// Number of candidates the problem evaluated.
    pub evaluations: usize,
}

impl Nsga2 {
    fn validate(&self) -> Result<(), GaError> {
        check_population(self.population)?;
        check_at_least_one("max_generations", self.max_generations)?;
        check_eta("crossover_eta", self.crossover_eta)?;
        check_eta("mutation_eta", self.mutation_eta)?;
        check_probability("crossover_probability", self.crossover_probability)?;
        Ok(())
    }

    /// Runs NSGA-II on `problem`. Same as [`run_with_observer`](Self::run_with_observer) with
    /// an observer that does nothing.
    ///
    /// # Errors
    /// A bad configuration or problem shape (before any evaluation), a batch answered with the
    /// wrong shape, or the problem's own error.
    pub fn run<P: Problem + ?Sized>(&self, problem: &mut P) -> Result<Nsga2Result, GaError> {
        self.run_with_observer(problem, |_| {})
    }

    /// Runs NSGA-II on `problem`, calling `observer` with each generation's record as soon as
    /// it is selected.
    ///
    /// # Errors
    /// As [`run`](Self::run).
    pub fn run_with_observer<P, F>(
        &self,
        problem: &mut P,
        mut observer: F,
    ) -> Result<Nsga2Result, GaError>
    where
        P: Problem + ?Sized,
        F: FnMut(&Nsga2Generation),
    {
        self.validate()?;
        let shape = Shape::of(problem)?;
        let p_mutation = mutation_probability(self.mutation_probability, shape.bounds.len())?;
        let mut rng = GaRng::new(self.seed);

        let variables: Vec<Vec<f64>> = (0..self.population)
            .map(|_| random_candidate(&shape.bounds, &mut rng))
            .collect();
        let objectives = shape.evaluate(problem, &variables, 0)?;
        let mut evaluations = variables.len();
        let mut current = ranked(0, variables, objectives)?;
        observer(&current);
        let mut history = Vec::with_capacity(self.max_generations);

        for generation in 1..self.max_generations {
            let offspring = self.offspring(&current, &shape, p_mutation, &mut rng);
            let offspring_objectives = shape.evaluate(problem, &offspring, generation)?;
            evaluations += offspring.len();

            let mut variables: Vec<Vec<f64>> = Vec::with_capacity(2 * self.population);
            let mut objectives: Vec<Vec<f64>> = Vec::with_capacity(2 * self.population);
            for c in &current.candidates {
                variables.push(c.variables.clone());
                objectives.push(c.objectives.clone());
            }
            variables.extend(offspring);
            objectives.extend(offspring_objectives);

            let survivors = select(&objectives, self.population)?;
            let (variables, objectives) = survivors
                .into_iter()
                .map(|i| (variables[i].clone(), objectives[i].clone()))
                .unzip();
            history.push(std::mem::replace(
                &mut current,
                ranked(generation, variables, objectives)?,
            ));
            observer(&current);
        }

        let pareto_front = current
            .candidates
            .iter()
            .filter(|c| c.rank == 0 && is_feasible(&c.objectives))
            .map(|c| ParetoPoint {
                variables: c.variables.clone(),
                objectives: c.objectives.clone(),
            })
            .collect();
        history.push(current);
        Ok(Nsga2Result {
            generations: history.len(),
            history,
            pareto_front,
            evaluations,
        })
    }

    /// `population` offspring of `current` by crowded tournament, SBX and polynomial mutation.
    fn offspring(
        &self,
        current: &Nsga2Generation,
        shape: &Shape,
        p_mutation: f64,
        rng: &mut GaRng,
    ) -> Vec<Vec<f64>> {
        let members = &current.candidates;
        let tournament = |rng: &mut GaRng| -> usize {
            let (a, b) = rng.two_distinct(members.len());
            let (ca, cb) = (&members[a], &members[b]);
            if ca.rank != cb.rank {
                if ca.rank < cb.rank {
                    a
                } else {
                    b
                }
            } else if ca.crowding != cb.crowding {
                if ca.crowding > cb.crowding {
                    a
                } else {
                    b
                }
            } else if rng.coin() {
                a
            } else {
                b
            }
        };
        let mut offspring = Vec::with_capacity(self.population + 1);
        while offspring.len() < self.population {
            let p1 = tournament(rng);
            let p2 = tournament(rng);
            let (mut c1, mut c2) = sbx(
                &members[p1].variables,
                &members[p2].variables,
                &shape.bounds,
                self.crossover_eta,
                self.crossover_probability,
                rng,
            );
            for child in [&mut c1, &mut c2] {
                polynomial_mutation(
                    child,
                    &shape.bounds,
                    self.mutation_eta,
                    p_mutation,
                    false,
                    rng,
                );
            }
            offspring.push(c1);
            offspring.push(c2);
        }
        offspring.truncate(self.population);
        offspring
    }
}

/// Indices of the `size` survivors of `objectives` (μ + λ selection by rank, then crowding).
fn select(objectives: &[Vec<f64>], size: usize) -> Result<Vec<usize>, GaError> {
    let mut survivors = Vec::with_capacity(size);
    for front in non_dominated_sort(objectives)? {
        if survivors.len() + front.len() <= size {
            survivors.extend(front);
        } else {
            let remaining = size - survivors.len();
            let distance = front_crowding(objectives, &front)?;
            let mut order: Vec<usize> = (0..front.len()).collect();
            order.sort_by(|&a, &b| distance[b].total_cmp(&distance[a]).then(a.cmp(&b)));
            survivors.extend(order[..remaining].iter().map(|&k| front[k]));
        }
        if survivors.len() == size {
            break;
        }
    }
    Ok(survivors)
}

/// Crowding distance of one front; 0 for every member of an infeasible front.
fn front_crowding(objectives: &[Vec<f64>], front: &[usize]) -> Result<Vec<f64>, GaError> {
    if front.iter().any(|&i| !is_feasible(&objectives[i])) {
        return Ok(vec![0.0; front.len()]);
    }
    let members: Vec<&[f64]> = front.iter().map(|&i| objectives[i].as_slice()).collect();
    crowding_distance(&members)
}

/// A generation's record with rank and crowding computed on the population itself.
fn ranked(
    generation: usize,
    variables: Vec<Vec<f64>>,
    objectives: Vec<Vec<f64>>,
) -> Result<Nsga2Generation, GaError> {
    let n = variables.len();
    let mut rank = vec![0; n];
    let mut crowding = vec![0.0; n];
    for (r, front) in non_dominated_sort(&objectives)?.into_iter().enumerate() {
        let distance = front_crowding(&objectives, &front)?;
        for (&i, d) in front.iter().zip(distance) {
            rank[i] = r;
            crowding[i] = d;
        }
    }
    let candidates = variables
        .into_iter()
        .zip(objectives)
        .enumerate()
        .map(|(i, (variables, objectives))| RankedCandidate {
            variables,
            objectives,
            rank: rank[i],
            crowding: crowding[i],
        })
        .collect();
    Ok(Nsga2Generation {
        generation,
        candidates,
    })
}
