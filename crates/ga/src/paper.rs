//! [`PaperGa`]: the single-objective elitist GA of Liu et al. (Machines 2022, 10, 428,
//! Sec. 2.3 and Fig. 9), real-coded.

use crate::config::{
    check_at_least_one, check_eta, check_population, check_probability, mutation_probability,
};
use crate::operators::{polynomial_mutation, random_candidate, sbx, GaRng};
use crate::problem::Shape;
use crate::{GaError, Problem};

/// The GA of the paper's Fig. 9, real-coded.
///
/// Each generation:
/// 1. **Rank** the population by fitness, ascending (fitness is objective 0; a candidate with
///    any non-finite objective has fitness `+∞`; ties keep population order).
/// 2. **Elitism**: the `elite_count` best pass unchanged (not re-evaluated).
/// 3. **Crossover**: `population − elite_count − mutated_count` children, made in pairs by
///    bounded SBX (`crossover_eta`, `crossover_probability`) of two parents, each chosen by a
///    binary tournament over the whole ranked population (two distinct members drawn uniformly,
///    the better-ranked wins); an odd last child is dropped. Children are not mutated.
/// 4. **Mutation into the worst places**: the `mutated_count` worst-ranked places are
///    refilled by bounded polynomial mutants (`mutation_eta`; each variable with
///    `mutation_probability`, at least one variable always perturbed) of parents chosen by the
///    same tournament ([`MutationParents::Tournament`], the default) or of the worst
///    candidates themselves ([`MutationParents::Worst`]).
/// 5. The children and the mutated candidates are evaluated as **one batch**, in that order.
///
/// The new population is `[elites…, crossover children…, mutated…]`. The run stops after
/// `max_generations` generations (the initial population is generation 0) or, if
/// `stall_generations` is `Some(k)`, as soon as the best fitness so far has not improved
/// for `k` generations (generation `g + k` evaluated without improvement since generation g;
/// if both hold, the reason is [`StopReason::Stall`]). An improvement, for this rule, lowers
/// the best fitness by more than `stall_tolerance` relative to the best at the last
/// improvement (the default 0: any strict decrease); the reported best is always the best
/// found. Same seed and same problem: bitwise the same run (a single ChaCha8 stream, no
/// threads).
///
/// Defaults were chosen on the textbook problems of [`crate::test_problems`] with the paper's
/// population of 20 (see the crate's tests for the budgets).
#[derive(Debug, Clone, PartialEq)]
pub struct PaperGa {
    /// Candidates per generation (the paper's 20); at least 4. Default 20.
    pub population: usize,
    /// Largest number of generations, counting the initial population as generation 0; at
    /// least 1. Default 300.
    pub max_generations: usize,
    /// Stop when the best fitness has not improved for this many generations; `None` disables
    /// it; `Some(0)` is an error. Default `Some(50)`.
    pub stall_generations: Option<usize>,
    /// Relative decrease of the best fitness that counts as an improvement for
    /// `stall_generations`: the stall clock restarts only when the best falls below
    /// `reference − stall_tolerance·|reference|`. Finite and ≥ 0. Default 0 (any decrease).
    pub stall_tolerance: f64,
    /// Best candidates passed on unchanged. Default 1.
    pub elite_count: usize,
    /// Places (the worst-ranked) filled by mutants each generation. `elite_count +
    /// mutated_count` must leave at least 2 places for crossover children. Default 6 (30 % of
    /// 20: on 4-D Rastrigin with population 20 it reached the global minimum more reliably
    /// than 4, 5, 7, 8 or 10).
    pub mutated_count: usize,
    /// SBX distribution index η_c (≥ 0; larger: children nearer their parents). Default 2
    /// (Deb & Agrawal 1995's choice; with the paper's small population it keeps the spread that
    /// η_c = 15 loses to premature convergence).
    pub crossover_eta: f64,
    /// Probability that a pair of parents is crossed at all (else the children are copies).
    /// Default 1.0 (the paper recombines every non-elite, non-worst place).
    pub crossover_probability: f64,
    /// Which candidates the mutants are made from. Default [`MutationParents::Tournament`].
    pub mutation_parents: MutationParents,
    /// Polynomial-mutation distribution index η_m (≥ 0). Default 20.
    pub mutation_eta: f64,
    /// Probability that each variable of a mutated candidate is perturbed; `None` is
    /// 1 / (number of variables). At least one variable is always perturbed. Default `None`.
    pub mutation_probability: Option<f64>,
    /// Seed of the ChaCha8 random stream. Default 0.
    pub seed: u64,
}

impl Default for PaperGa {
    fn default() -> Self {
        Self {
            population: 20,
            max_generations: 300,
            stall_generations: Some(50),
            stall_tolerance: 0.0,
            elite_count: 1,
            mutated_count: 6,
            crossover_eta: 2.0,
            crossover_probability: 1.0,
            mutation_parents: MutationParents::Tournament,
            mutation_eta: 20.0,
            mutation_probability: None,
            seed: 0,
        }
    }
}

/// Which candidates the `mutated_count` mutants of a [`PaperGa`] generation are made from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MutationParents {
    /// Each worst-ranked candidate is mutated in place (the most literal reading of the
    /// paper's "the worst solutions are mutated"). Its mutant is usually still among the
    /// worst, so it is mutated again next generation: a random walk that rarely joins the
    /// good part of the population.
    Worst,
    /// The worst places are refilled with mutants of parents chosen by the same binary
    /// tournament as crossover (as in MATLAB's `ga`, whose elite / crossover / mutation split
    /// the paper's description matches).
    Tournament,
}

/// How a candidate entered its generation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Origin {
    /// Drawn uniformly within the bounds (generation 0).
    Initial,
    /// Passed on unchanged from the previous generation.
    Elite,
    /// A child of SBX crossover.
    Crossover,
    /// A polynomial mutant (see [`MutationParents`]).
    Mutated,
}

/// One member of a [`PaperGa`] generation.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Design variables, in the problem's units and order.
    pub variables: Vec<f64>,
    /// Objective vector returned by the problem.
    pub objectives: Vec<f64>,
    /// Fitness (minimised): `objectives[0]`, or `+∞` if any objective is not finite.
    pub fitness: f64,
    /// How the candidate entered the generation.
    pub origin: Origin,
}

/// Record of one [`PaperGa`] generation.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperGeneration {
    /// Generation index; 0 is the initial population.
    pub generation: usize,
    /// Every candidate, in population order (elites, crossover children, mutated).
    pub candidates: Vec<Candidate>,
    /// Index in `candidates` of the best (first of equals).
    pub best_index: usize,
    /// Best fitness of this generation.
    pub best_fitness: f64,
    /// Mean fitness over the candidates with finite fitness (NaN if there are none).
    pub mean_fitness: f64,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// `max_generations` generations were run.
    GenerationLimit,
    /// The best fitness did not improve for `stall_generations` generations.
    Stall,
}

/// Outcome of a [`PaperGa`] run.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperGaResult {
    /// Every generation, in order (`history[g].generation == g`).
    pub history: Vec<PaperGeneration>,
    /// Best candidate found (first found of equals).
    pub best: Candidate,
    /// Its fitness (`+∞` if no candidate was feasible).
    pub best_fitness: f64,
    /// Generation at which the best fitness last improved.
    pub best_generation: usize,
    /// Number of generations run (`history.len()`).
    pub generations: usize,
    /// Number of candidates the problem evaluated.
    pub evaluations: usize,
    /// Why the run stopped.
    pub stop_reason: StopReason,
}

/// Fitness of an objective vector: objective 0, or `+∞` if any objective is not finite.
fn fitness_of(objectives: &[f64]) -> f64 {
    if objectives.iter().all(|x| x.is_finite()) {
        objectives[0]
    } else {
        f64::INFINITY
    }
}

impl PaperGa {
    /// Checks the configuration (the problem is checked by `Shape::of`).
    fn validate(&self) -> Result<(), GaError> {
        check_population(self.population)?;
        check_at_least_one("max_generations", self.max_generations)?;
        if let Some(stall) = self.stall_generations {
            check_at_least_one("stall_generations", stall)?;
        }
        if !(self.stall_tolerance.is_finite() && self.stall_tolerance >= 0.0) {
            return Err(GaError::InvalidParameter {
                name: "stall_tolerance",
                value: self.stall_tolerance.to_string(),
                allowed: "a finite relative tolerance >= 0",
            });
        }
        if self.elite_count + self.mutated_count + 2 > self.population {
            return Err(GaError::InvalidParameter {
                name: "elite_count + mutated_count",
                value: (self.elite_count + self.mutated_count).to_string(),
                allowed: "at most population - 2 (room for a pair of crossover children)",
            });
        }
        check_eta("crossover_eta", self.crossover_eta)?;
        check_eta("mutation_eta", self.mutation_eta)?;
        check_probability("crossover_probability", self.crossover_probability)?;
        Ok(())
    }

    /// Runs the GA on `problem`. Same as [`run_with_observer`](Self::run_with_observer) with an
    /// observer that does nothing.
    ///
    /// # Errors
    /// A bad configuration or problem shape (before any evaluation), a batch answered with the
    /// wrong shape, or the problem's own error.
    pub fn run<P: Problem + ?Sized>(&self, problem: &mut P) -> Result<PaperGaResult, GaError> {
        self.run_with_observer(problem, |_| {})
    }

    /// Runs the GA on `problem`, calling `observer` with each generation's record as soon as
    /// it is evaluated (e.g. to print progress).
    ///
    /// # Errors
    /// As [`run`](Self::run).
    pub fn run_with_observer<P, F>(
        &self,
        problem: &mut P,
        mut observer: F,
    ) -> Result<PaperGaResult, GaError>
    where
        P: Problem + ?Sized,
        F: FnMut(&PaperGeneration),
    {
        self.validate()?;
        let shape = Shape::of(problem)?;
        let p_mutation = mutation_probability(self.mutation_probability, shape.bounds.len())?;
        let mut rng = GaRng::new(self.seed);

        let initial: Vec<Vec<f64>> = (0..self.population)
            .map(|_| random_candidate(&shape.bounds, &mut rng))
            .collect();
        let objectives = shape.evaluate(problem, &initial, 0)?;
        let mut evaluations = initial.len();
        let candidates = initial
            .into_iter()
            .zip(objectives)
            .map(|(variables, objectives)| Candidate {
                fitness: fitness_of(&objectives),
                variables,
                objectives,
                origin: Origin::Initial,
            })
            .collect();
        let mut current = record(0, candidates);
        observer(&current);

        let mut best = current.candidates[current.best_index].clone();
        let mut best_generation = 0;
        // the best at the last improvement that counts for the stall rule, and its generation
        let (mut stall_reference, mut stall_generation) = (best.fitness, 0);
        let mut history = Vec::with_capacity(self.max_generations);
        let stop_reason = loop {
            let generation = current.generation;
            if self
                .stall_generations
                .is_some_and(|stall| generation - stall_generation >= stall)
            {
                break StopReason::Stall;
            }
            if generation + 1 >= self.max_generations {
                break StopReason::GenerationLimit;
            }
            let generation = generation + 1;
            let (elites, batch) = self.breed(&current, &shape, p_mutation, &mut rng);
            let n_children = batch.len() - self.mutated_count;
            let objectives = shape.evaluate(problem, &batch, generation)?;
            evaluations += batch.len();
            let mut candidates = elites;
            candidates.extend(batch.into_iter().zip(objectives).enumerate().map(
                |(k, (variables, objectives))| Candidate {
                    fitness: fitness_of(&objectives),
                    variables,
                    objectives,
                    origin: if k < n_children {
                        Origin::Crossover
                    } else {
                        Origin::Mutated
                    },
                },
            ));
            history.push(std::mem::replace(
                &mut current,
                record(generation, candidates),
            ));
            observer(&current);
            if current.best_fitness < best.fitness {
                best = current.candidates[current.best_index].clone();
                best_generation = generation;
            }
            // (a non-finite reference, e.g. every initial candidate failed: any finite best
            // is an improvement)
            let significant = !stall_reference.is_finite()
                || best.fitness < stall_reference - self.stall_tolerance * stall_reference.abs();
            if significant && best.fitness < stall_reference {
                stall_reference = best.fitness;
                stall_generation = generation;
            }
        };
        history.push(current);
        Ok(PaperGaResult {
            generations: history.len(),
            best_fitness: best.fitness,
            best,
            best_generation,
            evaluations,
            stop_reason,
            history,
        })
    }

    /// The elites (ready) and the batch to evaluate (crossover children, then mutated worst)
    /// of the generation after `current`.
    fn breed(
        &self,
        current: &PaperGeneration,
        shape: &Shape,
        p_mutation: f64,
        rng: &mut GaRng,
    ) -> (Vec<Candidate>, Vec<Vec<f64>>) {
        let population = &current.candidates;
        let mut ranked: Vec<usize> = (0..population.len()).collect();
        ranked.sort_by(|&a, &b| {
            population[a]
                .fitness
                .total_cmp(&population[b].fitness)
                .then(a.cmp(&b))
        });

        let elites: Vec<Candidate> = ranked[..self.elite_count]
            .iter()
            .map(|&i| Candidate {
                origin: Origin::Elite,
                ..population[i].clone()
            })
            .collect();

        let n_children = self.population - self.elite_count - self.mutated_count;
        let mut batch: Vec<Vec<f64>> = Vec::with_capacity(n_children + self.mutated_count);
        let n = ranked.len();
        let tournament = |rng: &mut GaRng| {
            let (a, b) = rng.two_distinct(n);
            ranked[a.min(b)]
        };
        while batch.len() < n_children {
            let p1 = tournament(rng);
            let p2 = tournament(rng);
            let (c1, c2) = sbx(
                &population[p1].variables,
                &population[p2].variables,
                &shape.bounds,
                self.crossover_eta,
                self.crossover_probability,
                rng,
            );
            batch.push(c1);
            if batch.len() < n_children {
                batch.push(c2);
            }
        }
        for k in 0..self.mutated_count {
            let i = match self.mutation_parents {
                MutationParents::Worst => ranked[n - self.mutated_count + k],
                MutationParents::Tournament => tournament(rng),
            };
            let mut x = population[i].variables.clone();
            polynomial_mutation(
                &mut x,
                &shape.bounds,
                self.mutation_eta,
                p_mutation,
                true,
                rng,
            );
            batch.push(x);
        }
        (elites, batch)
    }
}

/// A generation's record, with its best and mean fitness.
fn record(generation: usize, candidates: Vec<Candidate>) -> PaperGeneration {
    let mut best_index = 0;
    for (i, c) in candidates.iter().enumerate() {
        if c.fitness < candidates[best_index].fitness {
            best_index = i;
        }
    }
    let finite: Vec<f64> = candidates
        .iter()
        .map(|c| c.fitness)
        .filter(|f| f.is_finite())
        .collect();
    let mean_fitness = if finite.is_empty() {
        f64::NAN
    } else {
        finite.iter().sum::<f64>() / finite.len() as f64
    };
    PaperGeneration {
        generation,
        best_fitness: candidates[best_index].fitness,
        best_index,
        mean_fitness,
        candidates,
    }
}
