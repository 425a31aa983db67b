//! First-order and total Sobol indices of every measure of a Sobol
//! sweep run in Saltelli's arrangement, with bootstrap confidence intervals.
//!
//! With d variables and N base samples the dataset has N·(d+2) points; point `j·(d+2)+k` is
//! row j of A (k = 0), of B (k = 1), or of A with column k−2 taken from B (A_B^(k−2)). For each
//! measure f, over the blocks j that are complete (a block with any point whose status is not
//! `ok` — or `transient` in a fixed-mode study: diverged, not settled, quasi-periodic, chaotic,
//! implausible, invalid — or missing is dropped whole, and the number kept is reported):
//!
//! - V = variance of the 2·N values f(A) ∪ f(B);
//! - first order, Saltelli et al. (2010), *Comput. Phys. Commun.* 181, 259, Table 2 (b):
//!   S_i = mean(f(B)·(f(A_B^i) − f(A))) / V, with f centred on the mean of f(A) ∪ f(B) first
//!   (the same estimator in expectation, since E[f(A_B^i) − f(A)] = 0, but without the
//!   huge variance it has for a measure whose mean is large against its spread, such as
//!   `mesh_force_mean_n`);
//! - total, Jansen (1999), the same table (f): ST_i = ½·mean((f(A) − f(A_B^i))²) / V.
//!
//! The confidence intervals are percentile bootstrap intervals over the blocks (resampled with
//! replacement, seeded, [`DEFAULT_RESAMPLES`] resamples, 95 % by default). [`sobol_indices`]
//! is the pure estimator; [`sensitivity`] reads a dataset and writes `DIR/sensitivity.parquet`
//! (the bar chart is drawn by the figures crate). The bootstrap's options are checked before
//! anything is read ([`SensitivityOptions::validate`]): a level in (0, 1) and
//! [`MIN_RESAMPLES`]–[`MAX_RESAMPLES`] resamples, else a [`SensitivityError`].

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context};
use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::DataType;
use arrow::record_batch::RecordBatch;
use drivesweep_model::MEASURE_NAMES;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::dataset::layout::part_files;
use crate::dataset::read::{self as read, f64_col, get, u64_col};
use crate::dataset::sink::{unit_field, write_table, Table};

/// Bootstrap resamples unless told otherwise.
pub const DEFAULT_RESAMPLES: usize = 1000;

/// Fewest bootstrap resamples accepted: below this the percentile bounds rest on a handful
/// of values (at 95 %, 100 resamples leave 2.5 on each side of the interval).
pub(crate) const MIN_RESAMPLES: usize = 100;

/// Most bootstrap resamples accepted: each measure keeps 2·d values per resample (16 bytes
/// per variable), so a million resamples of six variables is about 100 MB per measure.
pub(crate) const MAX_RESAMPLES: usize = 1_000_000;

/// A Sobol-index estimate asked with an option outside its allowed range (found before any
/// file is read).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    /// An option's value is outside what it allows.
    #[error("sensitivity option `{name}` (--{name}) = {value}: allowed {allowed}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// The value given, as written.
        value: String,
        /// What it allows, in words.
        allowed: String,
    },
}

/// Checks the bootstrap's options: `level` in the open interval (0, 1) (NaN refused),
/// `resamples` within [`MIN_RESAMPLES`]–[`MAX_RESAMPLES`].
pub(crate) fn check_bootstrap(resamples: usize, level: f64) -> Result<(), SensitivityError> {
    if !(level > 0.0 && level < 1.0) {
        return Err(SensitivityError::InvalidOption {
            name: "level",
            value: format!("{level}"),
            allowed: "a confidence level in the open interval (0, 1), e.g. 0.95".to_string(),
        });
    }
    if !(MIN_RESAMPLES..=MAX_RESAMPLES).contains(&resamples) {
        return Err(SensitivityError::InvalidOption {
            name: "resamples",
            value: resamples.to_string(),
            allowed: format!(
                "{MIN_RESAMPLES} to {MAX_RESAMPLES} bootstrap resamples (default {DEFAULT_RESAMPLES})"
            ),
        });
    }
    Ok(())
}

/// First-order and total index of one variable (point estimates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Indices {
    /// First-order index S_i (Saltelli 2010).
    pub s1: f64,
    /// Total index ST_i (Jansen 1999).
    pub st: f64,
}

/// Indices of one variable with bootstrap confidence bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndicesCi {
    /// The point estimates.
    pub value: Indices,
    /// Lower bounds.
    pub lo: Indices,
    /// Upper bounds.
    pub hi: Indices,
}

/// Sensitivity of one measure.
#[derive(Debug, Clone)]
pub struct MeasureSensitivity {
    /// Measure name.
    pub measure: String,
    /// Saltelli blocks used (complete, finite).
    pub blocks: usize,
    /// Blocks dropped (a null value somewhere in the block).
    pub dropped: usize,
    /// Per variable, in the sweep's order; `None` when the measure does not vary (V = 0) or
    /// no block is complete.
    pub indices: Option<Vec<IndicesCi>>,
}

/// Saltelli-2010 first-order (on centred f) and Jansen total indices from f(A), f(B) and
/// f(A_B^i) (`fab[i]`), all over the same N rows. `None` when the variance is zero or N = 0.
pub(crate) fn sobol_indices(fa: &[f64], fb: &[f64], fab: &[Vec<f64>]) -> Option<Vec<Indices>> {
    let rows: Vec<usize> = (0..fa.len()).collect();
    indices_over(fa, fb, fab, &rows)
}

/// [`sobol_indices`] over the rows `rows` (repeats allowed: a bootstrap resample).
fn indices_over(fa: &[f64], fb: &[f64], fab: &[Vec<f64>], rows: &[usize]) -> Option<Vec<Indices>> {
    let n = rows.len();
    if n == 0 {
        return None;
    }
    let nf = n as f64;
    let mean = rows.iter().map(|&j| fa[j] + fb[j]).sum::<f64>() / (2.0 * nf);
    let var = rows
        .iter()
        .map(|&j| (fa[j] - mean).powi(2) + (fb[j] - mean).powi(2))
        .sum::<f64>()
        / (2.0 * nf);
    if !var.is_finite() || var <= 0.0 {
        return None;
    }
    Some(
        fab.iter()
            .map(|ab| {
                let (mut s1, mut st) = (0.0, 0.0);
                for &j in rows {
                    s1 += (fb[j] - mean) * (ab[j] - fa[j]);
                    st += (fa[j] - ab[j]).powi(2);
                }
                Indices {
                    s1: s1 / nf / var,
                    st: 0.5 * st / nf / var,
                }
            })
            .collect(),
    )
}

/// Percentile `q` (0–1, clamped) of sorted values (linear interpolation).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() || q.is_nan() {
        return f64::NAN;
    }
    let x = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < sorted.len() {
        sorted[i] * (1.0 - f) + sorted[i + 1] * f
    } else {
        sorted[i]
    }
}

/// Indices with percentile bootstrap intervals at `level` (in (0, 1), e.g. 0.95) from
/// `resamples` resamples of the rows ([`MIN_RESAMPLES`]–[`MAX_RESAMPLES`]), drawn from a
/// ChaCha8 stream seeded by `seed`. `Ok(None)` when the measure has no indices (see
/// [`sobol_indices`]); an error when an option is outside its range ([`check_bootstrap`]).
pub(crate) fn sobol_indices_ci(
    fa: &[f64],
    fb: &[f64],
    fab: &[Vec<f64>],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Result<Option<Vec<IndicesCi>>, SensitivityError> {
    check_bootstrap(resamples, level)?;
    let Some(value) = sobol_indices(fa, fb, fab) else {
        return Ok(None);
    };
    let n = fa.len();
    let d = fab.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s1s = vec![Vec::with_capacity(resamples); d];
    let mut sts = vec![Vec::with_capacity(resamples); d];
    let mut rows = vec![0usize; n];
    for _ in 0..resamples {
        for r in rows.iter_mut() {
            *r = rng.random_range(0..n);
        }
        if let Some(ix) = indices_over(fa, fb, fab, &rows) {
            for (i, x) in ix.iter().enumerate() {
                s1s[i].push(x.s1);
                sts[i].push(x.st);
            }
        }
    }
    let a = (1.0 - level) / 2.0;
    Ok(Some(
        (0..d)
            .map(|i| {
                s1s[i].sort_by(f64::total_cmp);
                sts[i].sort_by(f64::total_cmp);
                IndicesCi {
                    value: value[i],
                    lo: Indices {
                        s1: quantile(&s1s[i], a),
                        st: quantile(&sts[i], a),
                    },
                    hi: Indices {
                        s1: quantile(&s1s[i], 1.0 - a),
                        st: quantile(&sts[i], 1.0 - a),
                    },
                }
            })
            .collect(),
    ))
}

/// Splits the values of one measure over the N·(d+2) points of a Saltelli design into
/// f(A), f(B) and f(A_B^i), dropping every block j with a non-finite value (a diverged or
/// missing point); returns them and the number of blocks dropped.
pub(crate) fn saltelli_blocks(
    values: &[f64],
    n: usize,
    d: usize,
) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>, usize) {
    let stride = d + 2;
    let (mut fa, mut fb) = (Vec::new(), Vec::new());
    let mut fab = vec![Vec::new(); d];
    let mut dropped = 0;
    for j in 0..n {
        let block = &values[j * stride..(j + 1) * stride];
        if block.iter().any(|x| !x.is_finite()) {
            dropped += 1;
            continue;
        }
        fa.push(block[0]);
        fb.push(block[1]);
        for i in 0..d {
            fab[i].push(block[2 + i]);
        }
    }
    (fa, fb, fab, dropped)
}

/// Options of a Sobol-index estimate.
#[derive(Debug, Clone)]
pub struct SensitivityOptions {
    /// Dataset folder of a `sobol` sweep run with `saltelli: true`.
    pub dir: PathBuf,
    /// Bootstrap resamples, [`MIN_RESAMPLES`]–[`MAX_RESAMPLES`].
    pub resamples: usize,
    /// Confidence level of the intervals, in the open interval (0, 1).
    pub level: f64,
    /// Seed of the bootstrap.
    pub seed: u64,
}

impl SensitivityOptions {
    /// Checks every numeric option against its allowed range ([`check_bootstrap`]).
    pub fn validate(&self) -> Result<(), SensitivityError> {
        check_bootstrap(self.resamples, self.level)
    }
}

/// The Saltelli layout of a dataset from its `sweep.yaml`: (N, variable names and units).
pub(crate) fn saltelli_layout(dir: &Path) -> anyhow::Result<(u64, Vec<(String, String)>)> {
    let cfg = read::read_sweep_yaml(dir)?;
    let kind = cfg["design_kind"].as_str().unwrap_or("?");
    if kind != "sobol" {
        bail!(
            "{}: design_kind is `{kind}`; Sobol indices need a `sobol` design with `saltelli: true`",
            dir.join("sweep.yaml").display()
        );
    }
    let sobol = &cfg["design"]["sobol"];
    if sobol["saltelli"].as_bool() != Some(true) {
        bail!(
            "{}: the sobol design was run without `saltelli: true`; Sobol indices need Saltelli's \
             A, B, A_B^i arrangement",
            dir.join("sweep.yaml").display()
        );
    }
    let n = sobol["samples"]
        .as_u64()
        .context("sweep.yaml: design.sobol.samples missing")?;
    let vars: Vec<(String, String)> = cfg["variables"]
        .as_array()
        .context("sweep.yaml: variables missing")?
        .iter()
        .map(|v| {
            (
                v["name"].as_str().unwrap_or("?").to_string(),
                v["unit"].as_str().unwrap_or("-").to_string(),
            )
        })
        .collect();
    if vars.is_empty() {
        bail!("sweep.yaml: no variables");
    }
    Ok((n, vars))
}

/// The Sobol indices of a dataset: its variables and every measure's indices.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    /// The design's variables, (name, unit), in the order of each measure's indices.
    pub variables: Vec<(String, String)>,
    /// Per measure, in the order of [`MEASURE_NAMES`].
    pub measures: Vec<MeasureSensitivity>,
}

/// Reads the dataset, estimates the indices of every measure, writes `sensitivity.parquet`;
/// returns the variables and the indices.
pub fn sensitivity(args: &SensitivityOptions) -> anyhow::Result<Sensitivity> {
    args.validate()?;
    let dir = &args.dir;
    if !dir.join("sweep.yaml").is_file() {
        bail!(
            "{} is not a sweep dataset (no sweep.yaml); run `sweep run` on a sobol design with \
             `saltelli: true` first",
            dir.display()
        );
    }
    crate::dataset::layout::refuse_flat_layout(dir)?;
    let (n, vars) = saltelli_layout(dir)?;
    let d = vars.len();
    let stride = d as u64 + 2;
    let total = n * stride;
    let parts = part_files(dir)?;
    if parts.is_empty() {
        bail!("{}: no points/part-*.parquet files", dir.display());
    }
    // values[m][point]: NaN until read (a missing point drops its block like a diverged one).
    let mut values = vec![vec![f64::NAN; total as usize]; MEASURE_NAMES.len()];
    let analysed = read::analysed_status(&read::read_sweep_yaml(dir)?);
    read::for_each_dataset_batch(dir, "sweep sensitivity", |b| {
        let ids = u64_col(b, "point_id")?;
        let status = read::str_col(b, "status")?;
        let cols = MEASURE_NAMES
            .iter()
            .map(|m| f64_col(b, m))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for r in 0..b.num_rows() {
            let id = ids.value(r);
            if id >= total {
                bail!("point_id {id} outside the design's {total} points");
            }
            // only `ok` rows (`transient` ones in a fixed-mode study) are analysed: a point
            // off any steady state (not settled, quasi-periodic, chaotic) has the measures of
            // an unsettled window and is dropped with its block, as a diverged one is
            if status.value(r) != analysed {
                continue;
            }
            for (m, c) in cols.iter().enumerate() {
                values[m][id as usize] = get(c, r);
            }
        }
        Ok(())
    })?;
    let results: Vec<MeasureSensitivity> = values
        .par_iter()
        .enumerate()
        .map(|(m, v)| -> Result<MeasureSensitivity, SensitivityError> {
            let (fa, fb, fab, dropped) = saltelli_blocks(v, n as usize, d);
            let seed = args.seed ^ (m as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            Ok(MeasureSensitivity {
                measure: MEASURE_NAMES[m].to_string(),
                blocks: fa.len(),
                dropped,
                indices: sobol_indices_ci(&fa, &fb, &fab, args.resamples, args.level, seed)?,
            })
        })
        .collect::<Result<_, _>>()?;
    write_parquet(&dir.join("sensitivity.parquet"), &results, &vars, args)?;
    Ok(Sensitivity {
        variables: vars,
        measures: results,
    })
}

/// Writes `sensitivity.parquet`: one row per (measure, variable); every column dimensionless
/// (unit `-`), the estimators and the bootstrap's options in the file's metadata
/// `drivesweep.sensitivity`.
fn write_parquet(
    path: &Path,
    results: &[MeasureSensitivity],
    vars: &[(String, String)],
    args: &SensitivityOptions,
) -> anyhow::Result<()> {
    let (mut measure, mut variable, mut blocks) = (Vec::new(), Vec::new(), Vec::new());
    let mut cols: [Vec<Option<f64>>; 6] = Default::default();
    for r in results {
        for (i, (v, _)) in vars.iter().enumerate() {
            measure.push(r.measure.clone());
            variable.push(v.clone());
            blocks.push(r.blocks as u64);
            let x = r.indices.as_ref().map(|ix| ix[i]);
            let vals = [
                x.map(|x| x.value.s1),
                x.map(|x| x.lo.s1),
                x.map(|x| x.hi.s1),
                x.map(|x| x.value.st),
                x.map(|x| x.lo.st),
                x.map(|x| x.hi.st),
            ];
            for (c, v) in cols.iter_mut().zip(vals) {
                c.push(v.filter(|v| v.is_finite()));
            }
        }
    }
    let names = ["S1", "S1_lo", "S1_hi", "ST", "ST_lo", "ST_hi"];
    // every column is dimensionless: names, indices (fractions of the variance), block counts
    let mut fields = vec![
        unit_field("measure", DataType::Utf8, false, "-"),
        unit_field("variable", DataType::Utf8, false, "-"),
    ];
    fields.extend(
        names
            .iter()
            .map(|n| unit_field(n, DataType::Float64, true, "-")),
    );
    fields.push(unit_field("blocks", DataType::UInt64, false, "-"));
    let mut arrays: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from(measure)),
        Arc::new(StringArray::from(variable)),
    ];
    for c in cols {
        arrays.push(Arc::new(Float64Array::from(c)));
    }
    arrays.push(Arc::new(UInt64Array::from(blocks)));
    let metadata = [(
        "drivesweep.sensitivity".to_string(),
        format!(
            "first order: Saltelli 2010; total: Jansen 1999; percentile bootstrap over blocks, \
             {} resamples, level {}, seed {}",
            args.resamples, args.level, args.seed
        ),
    )];
    let table = Table::new(fields, &metadata);
    let batch = RecordBatch::try_new(table.schema()?, arrays)?;
    write_table(path, &table, &batch)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Plan;
    use crate::study::sweep_file::SweepFile;

    /// Ishigami function, a = 7, b = 0.1, on [−π, π]³.
    fn ishigami(x: &[f64]) -> f64 {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    #[test]
    fn ishigami_indices_match_analytic_values() {
        // The plan's own Sobol/Saltelli generator over three variables, mapped to [−π, π].
        let text = "name: t\nseed: 7\nsimulation: {dt_s: 1.0e-5, settle_s: 0.01, window_s: 0.01}\n\
            design:\n  sobol:\n    samples: 16384\n    saltelli: true\n    variables:\n      \
            flywheel_inertia_kgm2: {min: 0.1, max: 0.3}\n      support_span_mm: {min: 40, max: 120}\n      \
            axis_offset_mm: {min: 20, max: 60}\n";
        let file = SweepFile::parse(text, "t.yaml").unwrap();
        let plan = Plan::resolve(&file, "t.yaml", None).unwrap();
        let d = 3usize;
        let n = plan.points / (d as u64 + 2);
        let (mut fa, mut fb) = (Vec::new(), Vec::new());
        let mut fab = vec![Vec::new(); d];
        for j in 0..n {
            for k in 0..d + 2 {
                let p = plan.point(j * (d as u64 + 2) + k as u64);
                let x: Vec<f64> = p
                    .iter()
                    .zip(&plan.variables)
                    .map(|(v, var)| {
                        -std::f64::consts::PI
                            + 2.0 * std::f64::consts::PI * (v - var.min) / (var.max - var.min)
                    })
                    .collect();
                let f = ishigami(&x);
                match k {
                    0 => fa.push(f),
                    1 => fb.push(f),
                    _ => fab[k - 2].push(f),
                }
            }
        }
        let ix = sobol_indices_ci(&fa, &fb, &fab, 200, 0.95, 1)
            .unwrap()
            .unwrap();
        let s1 = [0.3139, 0.4424, 0.0];
        let st = [0.5576, 0.4424, 0.2437];
        for i in 0..d {
            let x = ix[i];
            assert!((x.value.s1 - s1[i]).abs() < 0.02, "S1[{i}] = {:?}", x);
            assert!((x.value.st - st[i]).abs() < 0.02, "ST[{i}] = {:?}", x);
            assert!(x.lo.s1 <= x.value.s1 && x.value.s1 <= x.hi.s1, "{x:?}");
            assert!(x.lo.st <= x.value.st && x.value.st <= x.hi.st, "{x:?}");
            // the analytic values lie within (slightly widened) intervals
            assert!(s1[i] > x.lo.s1 - 0.02 && s1[i] < x.hi.s1 + 0.02, "{x:?}");
            assert!(st[i] > x.lo.st - 0.02 && st[i] < x.hi.st + 0.02, "{x:?}");
        }
    }

    #[test]
    fn a_diverged_point_drops_its_whole_block() {
        // d = 2: blocks of 4; block 1 has a diverged A_B^0 point
        let v = [
            1.0,
            2.0,
            3.0,
            4.0,
            5.0,
            6.0,
            f64::NAN,
            8.0,
            9.0,
            10.0,
            11.0,
            12.0,
        ];
        let (fa, fb, fab, dropped) = saltelli_blocks(&v, 3, 2);
        assert_eq!(dropped, 1);
        assert_eq!(fa, vec![1.0, 9.0]);
        assert_eq!(fb, vec![2.0, 10.0]);
        assert_eq!(fab, vec![vec![3.0, 11.0], vec![4.0, 12.0]]);
    }

    #[test]
    fn constant_measure_has_no_indices() {
        let f = vec![1.0; 8];
        assert!(sobol_indices(&f, &f, std::slice::from_ref(&f)).is_none());
    }

    #[test]
    fn bootstrap_is_seeded() {
        let fa: Vec<f64> = (0..50).map(|i| (i as f64).sin()).collect();
        let fb: Vec<f64> = (0..50).map(|i| (i as f64 * 1.7).cos()).collect();
        let fab = vec![fa.iter().map(|x| x * 0.5).collect::<Vec<_>>()];
        let a = sobol_indices_ci(&fa, &fb, &fab, 100, 0.95, 3).unwrap();
        let b = sobol_indices_ci(&fa, &fb, &fab, 100, 0.95, 3).unwrap();
        assert!(a.is_some());
        assert_eq!(a, b);
    }

    /// `--level 1.5` panicked (index out of bounds in the percentile), `--level NaN` and
    /// `--resamples 0` gave NaN intervals: every option outside its range is refused, by name.
    #[test]
    fn bootstrap_options_outside_their_range_are_refused_by_name() {
        let fa: Vec<f64> = (0..50).map(|i| (i as f64).sin()).collect();
        let fb: Vec<f64> = (0..50).map(|i| (i as f64 * 1.7).cos()).collect();
        let fab = vec![fa.iter().map(|x| x * 0.5).collect::<Vec<_>>()];
        for level in [1.5, 1.0, 0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = sobol_indices_ci(&fa, &fb, &fab, 200, level, 3).unwrap_err();
            assert!(e.to_string().contains("`level`"), "{e}");
            assert!(e.to_string().contains("(0, 1)"), "{e}");
        }
        for resamples in [0, 1, MIN_RESAMPLES - 1, MAX_RESAMPLES + 1] {
            let e = sobol_indices_ci(&fa, &fb, &fab, resamples, 0.95, 3).unwrap_err();
            assert!(e.to_string().contains("`resamples`"), "{e}");
        }
        for (resamples, level) in [(MIN_RESAMPLES, 0.5), (MIN_RESAMPLES, 0.999), (1000, 1e-9)] {
            let ix = sobol_indices_ci(&fa, &fb, &fab, resamples, level, 3)
                .unwrap()
                .unwrap();
            assert!(ix
                .iter()
                .all(|x| x.lo.s1.is_finite() && x.hi.st.is_finite()));
        }
        // the library refuses them too, before reading anything
        let opts = SensitivityOptions {
            dir: PathBuf::from("/nonexistent"),
            resamples: 1000,
            level: 1.5,
            seed: 0,
        };
        let e = sensitivity(&opts).unwrap_err();
        assert!(e.to_string().contains("`level`"), "{e}");
    }
}
