//! Main effects, two-way means and the scatter subsample of a sweep dataset, gathered in one
//! streaming pass over its parts: numbers for the figures, no drawing.

use std::path::Path;

use anyhow::anyhow;
use serde_json::Value;

use crate::dataset::read::{
    analysed_status, f64_col, for_each_dataset_batch, get, read_sweep_yaml, str_col, u64_col,
    unsettled_words,
};

/// A varied parameter of a sweep, from `sweep.yaml`.
#[derive(Debug, Clone)]
pub struct SweepVariable {
    /// Parameter name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// The variables of a sweep dataset (from `sweep.yaml`).
pub fn sweep_variables(cfg: &Value) -> anyhow::Result<Vec<SweepVariable>> {
    cfg["variables"]
        .as_array()
        .ok_or_else(|| anyhow!("sweep.yaml: `variables` missing"))?
        .iter()
        .map(|v| {
            Ok(SweepVariable {
                name: v["name"]
                    .as_str()
                    .ok_or_else(|| anyhow!("sweep.yaml: variable without name"))?
                    .to_string(),
                unit: v["unit"].as_str().unwrap_or("-").to_string(),
                min: v["min"].as_f64().unwrap_or(f64::NAN),
                max: v["max"].as_f64().unwrap_or(f64::NAN),
            })
        })
        .collect()
}

/// Checks a measure name, listing the valid ones otherwise.
pub fn check_measure(name: &str) -> anyhow::Result<usize> {
    drivesweep_model::MEASURE_NAMES
        .iter()
        .position(|m| *m == name)
        .ok_or_else(|| {
            anyhow!(
                "unknown measure `{name}`; the measures are {}",
                drivesweep_model::MEASURE_NAMES.join(", ")
            )
        })
}

/// Bins of a random design's main effects.
pub const BINS: usize = 20;

/// Means of the 12 measures per level (factorial) or per bin (random designs) of one variable.
#[derive(Debug, Clone)]
pub struct MainEffect {
    /// Level value or bin centre, per group.
    pub x: Vec<f64>,
    /// Sum of each measure per group (finite values only).
    sum: Vec<[f64; 12]>,
    /// Count of finite values of each measure per group.
    count: Vec<[u64; 12]>,
    /// Welford's running mean and sum of squared deviations per group, for the standard
    /// error of a random design's bin means.
    welford: Vec<[(f64, f64); 12]>,
    /// `Some((min, max))`: equal bins; `None`: distinct levels.
    bins: Option<(f64, f64)>,
}

impl MainEffect {
    fn new(bins: Option<(f64, f64)>) -> Self {
        let x = match bins {
            Some((lo, hi)) => (0..BINS)
                .map(|b| lo + (hi - lo) * (b as f64 + 0.5) / BINS as f64)
                .collect(),
            None => Vec::new(),
        };
        let n = x.len();
        MainEffect {
            x,
            sum: vec![[0.0; 12]; n],
            count: vec![[0; 12]; n],
            welford: vec![[(0.0, 0.0); 12]; n],
            bins,
        }
    }

    /// Adds one point; returns its group.
    fn add(&mut self, value: f64, measures: &[f64; 12]) -> usize {
        let g = match self.bins {
            Some((lo, hi)) => {
                let u = if hi > lo {
                    (value - lo) / (hi - lo)
                } else {
                    0.0
                };
                ((u * BINS as f64).floor().max(0.0) as usize).min(BINS - 1)
            }
            None => match self.x.iter().position(|x| x.to_bits() == value.to_bits()) {
                Some(g) => g,
                None => {
                    self.x.push(value);
                    self.sum.push([0.0; 12]);
                    self.count.push([0; 12]);
                    self.welford.push([(0.0, 0.0); 12]);
                    self.x.len() - 1
                }
            },
        };
        for (m, v) in measures.iter().enumerate() {
            if v.is_finite() {
                self.sum[g][m] += v;
                self.count[g][m] += 1;
                let (mean, m2) = &mut self.welford[g][m];
                let delta = v - *mean;
                *mean += delta / self.count[g][m] as f64;
                *m2 += delta * (v - *mean);
            }
        }
        g
    }

    /// (x, mean) of measure `m`, sorted by x, groups without a finite value left out.
    pub fn means(&self, m: usize) -> Vec<(f64, f64)> {
        self.means_with_errors(m)
            .into_iter()
            .map(|(x, mean, _)| (x, mean))
            .collect()
    }

    /// Whether the groups are equal bins of a random design (else a factorial's levels).
    pub fn binned(&self) -> bool {
        self.bins.is_some()
    }

    /// (x, mean, standard error of the mean) of measure `m`, sorted by x. The standard error
    /// s/√n (s the sample standard deviation in the group) is that of a random design's bin
    /// mean; a factorial's level means are exact averages over the other levels, so 0 there
    /// (and 0 for a group of one point).
    pub fn means_with_errors(&self, m: usize) -> Vec<(f64, f64, f64)> {
        let mut out: Vec<(f64, f64, f64)> = (0..self.x.len())
            .filter(|&g| self.count[g][m] > 0)
            .map(|g| {
                let n = self.count[g][m];
                let se = if self.bins.is_some() && n > 1 {
                    (self.welford[g][m].1 / (n - 1) as f64 / n as f64).sqrt()
                } else {
                    0.0
                };
                (self.x[g], self.sum[g][m] / n as f64, se)
            })
            .collect();
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }
}

/// One point of the scatter subsample, ordered by its priority then `point_id`.
#[derive(Debug, Clone)]
pub struct Sampled {
    /// splitmix64 of `point_id`: the smallest are kept.
    pub priority: u64,
    /// The point.
    pub point_id: u64,
    /// The variables' values.
    pub x: Vec<f64>,
    /// The 12 measures (NaN when null or when the row's status is not `ok`).
    pub measures: [f64; 12],
}

impl PartialEq for Sampled {
    fn eq(&self, o: &Self) -> bool {
        (self.priority, self.point_id) == (o.priority, o.point_id)
    }
}

impl Eq for Sampled {}

impl PartialOrd for Sampled {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

impl Ord for Sampled {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (self.priority, self.point_id).cmp(&(o.priority, o.point_id))
    }
}

/// splitmix64: the deterministic priority of a point in the scatter subsample.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What one streaming pass over a sweep dataset gathers.
#[derive(Debug, Clone)]
pub struct SweepAggregate {
    /// The varied parameters.
    pub variables: Vec<SweepVariable>,
    /// Main effects per variable.
    pub effects: Vec<MainEffect>,
    /// Subsample for the scatter-matrix, by `point_id`.
    pub sample: Vec<Sampled>,
    /// Full factorial: for each pair of variables (i < j), the sum and
    /// count of the measure's finite values at each pair of levels (level of i, level of j),
    /// keyed by the levels' positions in `effects[i].x` and `effects[j].x`. Empty otherwise.
    pub pair_sums: Vec<PairCells>,
    /// Rows read.
    pub rows: u64,
    /// Rows analysed, the only rows whose measures enter the figures: status `ok` in a
    /// periodic study, `transient` in a fixed-mode one ([`analysed_status`]).
    pub analysed: u64,
    /// Rows with status `not_settled` (their measures are left out, as a diverged row's).
    pub not_settled: u64,
    /// Rows with status `quasi_periodic` (left out).
    pub quasi_periodic: u64,
    /// Rows with status `chaotic` (left out).
    pub chaotic: u64,
    /// Rows with status `unstable` (a periodic orbit a rig would leave; left out).
    pub unstable: u64,
}

impl SweepAggregate {
    /// Rows that reached no stable periodic steady state: `not_settled`, `quasi_periodic`,
    /// `chaotic`, `unstable`.
    pub fn unsettled(&self) -> u64 {
        self.not_settled + self.quasi_periodic + self.chaotic + self.unstable
    }

    /// [`Self::unsettled`] by status, in words ([`unsettled_words`]).
    pub fn unsettled_words(&self) -> String {
        unsettled_words(&[
            ("not_settled", self.not_settled),
            ("quasi_periodic", self.quasi_periodic),
            ("chaotic", self.chaotic),
            ("unstable", self.unstable),
        ])
    }
}

/// One pair of variables (i, j) of a full factorial: sum and count of a measure per cell.
#[derive(Debug, Clone)]
pub struct PairCells {
    /// The pair, i < j.
    pub vars: (usize, usize),
    /// (level of i, level of j) → (sum of the finite values, their count).
    pub cells: std::collections::BTreeMap<(usize, usize), (f64, u64)>,
}

impl PairCells {
    /// (value of i, value of j, mean) of every cell with a finite value.
    pub fn means(&self, effects: &[MainEffect]) -> Vec<(f64, f64, f64)> {
        let (i, j) = self.vars;
        self.cells
            .iter()
            .filter(|(_, c)| c.1 > 0)
            .map(|(&(a, b), c)| (effects[i].x[a], effects[j].x[b], c.0 / c.1 as f64))
            .collect()
    }
}

/// Reads every part of a dataset in record batches: main effects, a deterministic
/// subsample of at most `max_sample` points (the smallest splitmix64 hashes of `point_id`),
/// and for a full factorial the two-way means of measure `pair_measure`. Only the rows of
/// [`analysed_status`] carry measures into them (`ok`, or `transient` in a fixed-mode study; a
/// `not_settled`, `quasi_periodic` or `chaotic` row's are those of a window off any steady
/// state, a diverged one's are null).
pub fn aggregate_sweep(
    dir: &Path,
    max_sample: u64,
    pair_measure: usize,
) -> anyhow::Result<SweepAggregate> {
    use std::collections::BinaryHeap;
    let cfg = read_sweep_yaml(dir)?;
    let analysed_label = analysed_status(&cfg);
    let variables = sweep_variables(&cfg)?;
    let factorial = cfg["design_kind"].as_str() == Some("full_factorial");
    let mut effects: Vec<MainEffect> = variables
        .iter()
        .map(|v| MainEffect::new((!factorial).then_some((v.min, v.max))))
        .collect();
    let d = variables.len();
    let mut pair_sums: Vec<PairCells> = if factorial {
        (0..d)
            .flat_map(|i| (i + 1..d).map(move |j| (i, j)))
            .map(|vars| PairCells {
                vars,
                cells: Default::default(),
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut heap: BinaryHeap<Sampled> = BinaryHeap::new();
    let (mut rows, mut analysed, mut not_settled) = (0u64, 0u64, 0u64);
    let (mut quasi_periodic, mut chaotic, mut unstable) = (0u64, 0u64, 0u64);
    let mut groups = vec![0usize; d];
    for_each_dataset_batch(dir, "sweep plot", |b| {
        let ids = u64_col(b, "point_id")?;
        let status = str_col(b, "status")?;
        let vcols = variables
            .iter()
            .map(|v| f64_col(b, &v.name))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mcols = drivesweep_model::MEASURE_NAMES
            .iter()
            .map(|m| f64_col(b, m))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for r in 0..b.num_rows() {
            rows += 1;
            let settled = status.value(r) == analysed_label;
            match status.value(r) {
                _ if settled => analysed += 1,
                "not_settled" => not_settled += 1,
                "quasi_periodic" => quasi_periodic += 1,
                "chaotic" => chaotic += 1,
                "unstable" => unstable += 1,
                _ => {}
            }
            let mut m = [f64::NAN; 12];
            if settled {
                for (k, c) in mcols.iter().enumerate() {
                    m[k] = get(c, r);
                }
            }
            let x: Vec<f64> = vcols.iter().map(|c| get(c, r)).collect();
            for ((e, &xv), g) in effects.iter_mut().zip(&x).zip(groups.iter_mut()) {
                *g = e.add(xv, &m);
            }
            if m[pair_measure].is_finite() {
                for p in &mut pair_sums {
                    let cell = p.cells.entry((groups[p.vars.0], groups[p.vars.1]));
                    let c = cell.or_insert((0.0, 0));
                    c.0 += m[pair_measure];
                    c.1 += 1;
                }
            }
            let id = ids.value(r);
            let prio = mix(id);
            let s = Sampled {
                priority: prio,
                point_id: id,
                x,
                measures: m,
            };
            if (heap.len() as u64) < max_sample {
                heap.push(s);
            } else if heap.peek().is_some_and(|top| s < *top) {
                heap.pop();
                heap.push(s);
            }
        }
        Ok(())
    })?;
    let mut sample = heap.into_vec();
    sample.sort_by_key(|s| s.point_id);
    Ok(SweepAggregate {
        variables,
        effects,
        sample,
        pair_sums,
        rows,
        analysed,
        not_settled,
        quasi_periodic,
        chaotic,
        unstable,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bin_means_carry_their_standard_error_and_levels_none() {
        // four points in bin 0 of [0, 1] with measure 0 = 1, 2, 3, 4 (and far above zero,
        // where a sum of squares would cancel): mean 2.5, s = √(5/3), s/√4
        let want = (5.0f64 / 3.0).sqrt() / 2.0;
        for offset in [0.0, 1.0e8] {
            let mut e = MainEffect::new(Some((0.0, 1.0)));
            for v in [1.0, 2.0, 3.0, 4.0] {
                let mut m = [f64::NAN; 12];
                m[0] = offset + v;
                assert_eq!(e.add(0.01, &m), 0);
            }
            let got = e.means_with_errors(0);
            assert_eq!(got.len(), 1, "only bin 0 has points");
            assert!((got[0].1 - (offset + 2.5)).abs() <= 1e-7, "{got:?}");
            assert!(
                (got[0].2 - want).abs() < 1e-6,
                "offset {offset}: {} vs {want}",
                got[0].2
            );
            assert!(
                e.means_with_errors(1).is_empty(),
                "measure 1 was never finite"
            );
        }
        // a factorial's levels: exact averages, no error bar
        let mut e = MainEffect::new(None);
        for v in [1.0, 3.0] {
            let mut m = [0.0; 12];
            m[0] = v;
            e.add(0.2, &m);
        }
        assert_eq!(e.means_with_errors(0), vec![(0.2, 2.0, 0.0)]);
    }
}
