//! The driveline as an optimisation problem for `drivesweep-ga`: a generation of candidates
//! simulated as one batch at every operating point, fitness from the objectives.

use std::collections::HashMap;

use drivesweep_ga::Problem;
use drivesweep_model::batch::{simulate_batch, BatchOptions, SetOutcome};
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::{Measures, Params, Simulation, Status};

use super::{Optimiser, OptimizeError, Plan};
use crate::study::optimization_file::Combine;
/// How a candidate's evaluation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CandidateStatus {
    /// Periodic mode: a verified steady state (`ok`) with finite measures at every operating
    /// point.
    Ok,
    /// Fixed mode: simulated at every operating point with finite measures, each a
    /// `transient` (the time history the study asked for, not a steady state); scored as an
    /// `ok` candidate is in the periodic mode.
    Transient,
    /// Periodic mode: reached no steady state, and no other motion was decided, within
    /// `max_settle_periods` at some operating point (and diverged at none); failed like a
    /// diverged candidate.
    NotSettled,
    /// Periodic mode: quasi-periodic motion at some operating point (and diverged at none): no
    /// steady state whose measures could be scored; failed like a diverged candidate.
    QuasiPeriodic,
    /// Periodic mode: chaotic motion at some operating point (and diverged at none): no steady
    /// state whose measures could be scored; failed like a diverged candidate.
    Chaotic,
    /// Diverged (or gave a non-finite measure) at some operating point.
    Diverged,
    /// Finite measures beyond the model's physical scales at some operating point (and
    /// diverged at none); failed like a diverged candidate, so the search never optimises
    /// towards a response the model does not describe.
    Implausible,
    /// Its parameter set failed validation (e.g. dt above the RK4 bound) and was not simulated.
    Invalid,
    /// An operating point's periodic orbit is unstable (the `floquet` setting found a
    /// multiplier outside the unit circle): a rig would not show the measures scored.
    Unstable,
}

impl CandidateStatus {
    /// `"ok"`, `"transient"`, `"not_settled"`, `"quasi_periodic"`, `"chaotic"`,
    /// `"diverged"`, `"implausible"`, `"invalid"` or `"unstable"`.
    pub fn as_str(self) -> &'static str {
        match self {
            CandidateStatus::Ok => "ok",
            CandidateStatus::Transient => "transient",
            CandidateStatus::NotSettled => "not_settled",
            CandidateStatus::QuasiPeriodic => "quasi_periodic",
            CandidateStatus::Chaotic => "chaotic",
            CandidateStatus::Diverged => "diverged",
            CandidateStatus::Implausible => "implausible",
            CandidateStatus::Invalid => "invalid",
            CandidateStatus::Unstable => "unstable",
        }
    }
}

/// A simulation's status and measures at one operating point (`None`, `None`: not simulated;
/// measures `None`: diverged; a `not_settled` simulation has the measures of its last window).
pub type PointOutcome = (Option<Status>, Option<Measures>);

/// What the batch gave one design: its outcome at every operating point and, if it diverged,
/// a message; `Err` (the message) if its parameter set is invalid and it was not simulated.
type DesignOutcome = Result<(Vec<PointOutcome>, Option<String>), String>;

/// One candidate's evaluation over every operating point.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// How it ended.
    pub status: CandidateStatus,
    /// Per operating point: the simulation's status and measures (`None`: diverged or not run).
    pub outcomes: Vec<PointOutcome>,
    /// Relative objectives J (one per objective, combined over operating points; `+∞` when the
    /// candidate failed).
    pub relative: Vec<f64>,
    /// Weighted mean of `relative` (`+∞` when the candidate failed).
    pub fitness: f64,
    /// Why it failed, if it did.
    pub message: Option<String>,
}

/// A failed candidate, as recorded in `best.json`.
#[derive(Debug, Clone)]
pub struct Failure {
    /// Generation whose batch held it.
    pub generation: usize,
    /// Its design variables.
    pub variables: Vec<f64>,
    /// `not_settled`, `quasi_periodic`, `chaotic`, `implausible`, `diverged` or `invalid`.
    pub status: CandidateStatus,
    /// What went wrong.
    pub message: String,
}

/// The status every point of a valid candidate has under the setting `sim`: `ok` (a verified
/// steady state) in the periodic mode, `transient` in the fixed mode, whose every result is one.
pub(super) fn expected_status(sim: &Simulation) -> Status {
    if sim.periodic() {
        Status::Ok
    } else {
        Status::Transient
    }
}

/// Why a candidate simulated at every operating point (`sims`, in order) failed, or `None`
/// when every simulation has the status its mode expects ([`expected_status`]): the
/// operating points where it diverged, was implausible, or reached no periodic steady state
/// (not settled, with their `steady_error`; quasi-periodic; chaotic), each with the reason
/// its measures cannot be scored, under the setting `sim`.
pub(super) fn failure_message(sims: &[SetOutcome], sim: &Simulation) -> Option<String> {
    let at = |status: Status| -> Vec<String> {
        sims.iter()
            .enumerate()
            .filter(|(_, o)| o.status == status)
            .map(|(k, o)| match o.info.steady_error {
                Some(e) if status == Status::NotSettled => format!("{k} (steady_error {e:.3e})"),
                _ => k.to_string(),
            })
            .collect()
    };
    let expected = expected_status(sim);
    let mut problems = Vec::new();
    let diverged = at(Status::Diverged);
    if !diverged.is_empty() {
        problems.push(format!(
            "diverged at operating point {}",
            diverged.join(", ")
        ));
    }
    let implausible = at(Status::Implausible);
    if !implausible.is_empty() {
        problems.push(format!(
            "implausible (a response beyond the model's physical scales: displacement, mesh \
             deflection or speed fluctuation) at operating point {}",
            implausible.join(", ")
        ));
    }
    let unsettled = at(Status::NotSettled);
    if !unsettled.is_empty() {
        problems.push(format!(
            "not settled (no periodic steady state within max_settle_periods = {}, steady_tol = \
             {:e}: its measures are those of an unsettled window) at operating point {}",
            sim.max_settle_periods,
            sim.steady_tol,
            unsettled.join(", ")
        ));
    }
    for (status, why) in [
        (
            Status::QuasiPeriodic,
            "quasi-periodic (the motion never repeats, so there is no steady state whose \
             measures could be scored)",
        ),
        (
            Status::Chaotic,
            "chaotic (the motion never repeats, so there is no steady state whose measures \
             could be scored)",
        ),
        (
            Status::Unstable,
            "unstable (the periodic orbit has a Floquet multiplier outside the unit circle, \
             so no rig would show the measures scored)",
        ),
    ] {
        let points = at(status);
        if !points.is_empty() {
            problems.push(format!("{why} at operating point {}", points.join(", ")));
        }
    }
    // a status of the other mode (a transient in the periodic mode, say) is no valid result
    let other: Vec<String> = sims
        .iter()
        .enumerate()
        .filter(|(_, o)| {
            o.status != expected
                && !matches!(
                    o.status,
                    Status::Diverged
                        | Status::Implausible
                        | Status::NotSettled
                        | Status::QuasiPeriodic
                        | Status::Chaotic
                        | Status::Unstable
                )
        })
        .map(|(k, o)| format!("{k} ({})", o.status.as_str()))
        .collect();
    if !other.is_empty() {
        problems.push(format!(
            "a status other than `{}`, the one its mode gives (for `ok`: a verified steady \
             state), at operating point {}",
            expected.as_str(),
            other.join(", ")
        ));
    }
    (!problems.is_empty()).then(|| problems.join("; "))
}

/// The bit pattern of a design, a key that identifies re-used candidates (elites, survivors).
pub(crate) fn design_key(design: &[f64]) -> Vec<u64> {
    design.iter().map(|x| x.to_bits()).collect()
}

/// The driveline model as a [`Problem`]: each call of `evaluate` (one generation) builds the
/// parameter sets of every candidate at every operating point and runs them as **one**
/// [`simulate_batch`] call.
pub struct DrivelineProblem<'a> {
    pub(super) plan: &'a Plan,
    /// Baseline measures at each operating point (the normalisation).
    pub(super) baseline: Vec<Measures>,
    /// The baseline's own evaluation (fitness 1).
    baseline_evaluation: Evaluation,
    options: BatchOptions,
    generation: usize,
    pub(super) simulations: usize,
    evaluations: HashMap<Vec<u64>, Evaluation>,
    pub(super) failures: Vec<Failure>,
}

impl<'a> DrivelineProblem<'a> {
    /// Simulates the baseline design at every operating point (one batch) and keeps its
    /// measures as the normalisation.
    ///
    /// # Errors
    /// The baseline diverges, or an objective's baseline value is zero or not finite.
    pub fn new(plan: &'a Plan) -> Result<Self, OptimizeError> {
        let lanes = SimdWidth::detect().lanes();
        let options = BatchOptions {
            // One lane group per rayon task, so even a small generation uses every core.
            chunk_sets: lanes,
            simd: None,
            // the fitness reads the section-10 measures only
            orders: drivesweep_model::OrderList::none(),
        };
        let mut problem = DrivelineProblem {
            plan,
            baseline: Vec::new(),
            baseline_evaluation: Evaluation {
                status: CandidateStatus::Ok,
                outcomes: Vec::new(),
                relative: Vec::new(),
                fitness: 1.0,
                message: None,
            },
            options,
            generation: 0,
            simulations: 0,
            evaluations: HashMap::new(),
            failures: Vec::new(),
        };
        let design = plan.baseline_design();
        let outcomes = problem.simulate(std::slice::from_ref(&design))?.remove(0);
        let (outcomes, message) = match outcomes {
            Ok(o) => o,
            Err(message) => return Err(OptimizeError::Baseline(message)),
        };
        let mut baseline = Vec::with_capacity(outcomes.len());
        for (k, (status, measures)) in outcomes.iter().enumerate() {
            let Some(m) = measures else {
                return Err(OptimizeError::Baseline(format!(
                    "the simulation {} at operating point {k} {}",
                    status.map_or("failed", Status::as_str),
                    plan.operating_point_json(k)
                )));
            };
            for o in &plan.objectives {
                let v = m.to_array()[o.index];
                if !(v.is_finite() && v > 0.0) {
                    return Err(OptimizeError::Baseline(format!(
                        "objective `{}` is {v}{} at operating point {k} {}; it cannot normalise the objective (choose another measure)",
                        o.measure,
                        if o.unit == "-" { String::new() } else { format!(" {}", o.unit) },
                        plan.operating_point_json(k)
                    )));
                }
            }
            baseline.push(*m);
        }
        if let Some(message) = message {
            let hint = if outcomes.iter().any(|(s, _)| {
                matches!(
                    s,
                    Some(Status::NotSettled | Status::QuasiPeriodic | Status::Chaotic)
                )
            }) {
                "; it cannot normalise the objectives (raise simulation.max_settle_periods or \
                 simulation.steady_tol)"
            } else {
                ""
            };
            return Err(OptimizeError::Baseline(format!("{message}{hint}")));
        }
        problem.baseline = baseline;
        problem.baseline_evaluation = problem.score(outcomes, None);
        Ok(problem)
    }

    /// Simulates every design at every operating point in one batch. Per design: the outcome
    /// at each operating point and a failure message (`Err` if its parameter set is invalid).
    fn simulate(&mut self, designs: &[Vec<f64>]) -> Result<Vec<DesignOutcome>, OptimizeError> {
        let n_ops = self.plan.operating_points.len();
        let mut sets = Vec::with_capacity(designs.len() * n_ops);
        let mut invalid: Vec<Option<String>> = vec![None; designs.len()];
        for (c, design) in designs.iter().enumerate() {
            let candidate_sets: Vec<Params> = (0..n_ops)
                .map(|k| self.plan.parameter_set(design, k))
                .collect();
            match candidate_sets
                .iter()
                .enumerate()
                .find_map(|(k, p)| p.validate(&self.plan.simulation).err().map(|e| (k, e)))
            {
                Some((k, e)) => invalid[c] = Some(format!("operating point {k}: {e}")),
                None => sets.extend(candidate_sets),
            }
        }
        let outcomes = if sets.is_empty() {
            Vec::new()
        } else {
            simulate_batch(&sets, &self.plan.simulation, &self.options)
                .map_err(|(index, source)| OptimizeError::Simulation { index, source })?
        };
        self.simulations += sets.len();
        let mut next = outcomes.into_iter();
        Ok(invalid
            .into_iter()
            .map(|message| match message {
                Some(m) => Err(m),
                None => {
                    let sims: Vec<SetOutcome> = next.by_ref().take(n_ops).collect();
                    let message = failure_message(&sims, &self.plan.simulation);
                    let per_op: Vec<PointOutcome> =
                        sims.iter().map(|o| (Some(o.status), o.measures)).collect();
                    Ok((per_op, message))
                }
            })
            .collect())
    }

    /// The relative objectives and fitness of one candidate's outcomes.
    pub(super) fn score(&self, outcomes: Vec<PointOutcome>, message: Option<String>) -> Evaluation {
        let n = self.plan.objectives.len();
        let failed = |status, outcomes, message| Evaluation {
            status,
            outcomes,
            relative: vec![f64::INFINITY; n],
            fitness: f64::INFINITY,
            message: Some(message),
        };
        if let Some(message) = message {
            // diverged anywhere is the worst failure, then implausible, then chaotic,
            // quasi-periodic and not settled
            let any = |st: Status| outcomes.iter().any(|(s, _)| *s == Some(st));
            let status = if any(Status::Diverged) {
                CandidateStatus::Diverged
            } else if any(Status::Implausible) {
                CandidateStatus::Implausible
            } else if any(Status::Chaotic) {
                CandidateStatus::Chaotic
            } else if any(Status::Unstable) {
                CandidateStatus::Unstable
            } else if any(Status::QuasiPeriodic) {
                CandidateStatus::QuasiPeriodic
            } else if any(Status::NotSettled) {
                CandidateStatus::NotSettled
            } else {
                CandidateStatus::Diverged
            };
            return failed(status, outcomes, message);
        }
        let mut relative = Vec::with_capacity(n);
        for o in &self.plan.objectives {
            let ratios: Vec<f64> = outcomes
                .iter()
                .zip(&self.baseline)
                .map(|((_, m), b)| {
                    m.map_or(f64::NAN, |m| m.to_array()[o.index] / b.to_array()[o.index])
                })
                .collect();
            let j = match self.plan.combine {
                Combine::Mean => ratios.iter().sum::<f64>() / ratios.len() as f64,
                Combine::Worst => ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            };
            if !j.is_finite() || ratios.iter().any(|r| !r.is_finite()) {
                return failed(
                    CandidateStatus::Diverged,
                    outcomes,
                    format!("measure `{}` is not finite", o.measure),
                );
            }
            relative.push(j);
        }
        let fitness = relative
            .iter()
            .zip(&self.plan.objectives)
            .map(|(j, o)| j * o.normalised_weight)
            .sum();
        Evaluation {
            status: if self.plan.simulation.periodic() {
                CandidateStatus::Ok
            } else {
                CandidateStatus::Transient
            },
            outcomes,
            relative,
            fitness,
            message: None,
        }
    }

    /// The evaluation of a design already evaluated (every design handed out by the
    /// optimisers was).
    pub fn evaluation(&self, design: &[f64]) -> Option<&Evaluation> {
        self.evaluations.get(&design_key(design))
    }

    /// The baseline design's evaluation (fitness 1, every J 1).
    pub fn baseline_evaluation(&self) -> &Evaluation {
        &self.baseline_evaluation
    }
}

impl Problem for DrivelineProblem<'_> {
    type Error = OptimizeError;

    fn bounds(&self) -> Vec<(f64, f64)> {
        self.plan.variables.iter().map(|v| (v.min, v.max)).collect()
    }

    fn n_objectives(&self) -> usize {
        self.plan.n_objectives()
    }

    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, OptimizeError> {
        let results = self.simulate(candidates)?;
        let mut objectives = Vec::with_capacity(candidates.len());
        for (design, result) in candidates.iter().zip(results) {
            let evaluation = match result {
                Ok((outcomes, message)) => self.score(outcomes, message),
                Err(message) => Evaluation {
                    status: CandidateStatus::Invalid,
                    outcomes: vec![(None, None); self.plan.operating_points.len()],
                    relative: vec![f64::INFINITY; self.plan.objectives.len()],
                    fitness: f64::INFINITY,
                    message: Some(message),
                },
            };
            if let Some(message) = &evaluation.message {
                self.failures.push(Failure {
                    generation: self.generation,
                    variables: design.clone(),
                    status: evaluation.status,
                    message: message.clone(),
                });
            }
            objectives.push(match self.plan.optimiser {
                Optimiser::Paper(_) => vec![evaluation.fitness],
                Optimiser::Nsga2(_) => evaluation.relative.clone(),
            });
            self.evaluations.insert(design_key(design), evaluation);
        }
        self.generation += 1;
        Ok(objectives)
    }
}
