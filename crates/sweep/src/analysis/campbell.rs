//! The Campbell diagram of a case and its critical speeds: natural frequencies against shaft
//! speed, the lines of shaft orders f = k·rpm/60, and every crossing of the two inside a speed
//! range, numbers only (the figure is `drivesweep-figures`' `campbell`).
//!
//! The modes are those of `drivesweep_model::modes` (docs/model.md §8): a linearisation with
//! no speed-dependent term (no gyroscopic effect, straight joints, mean mesh stiffness), so
//! each natural frequency is the same at every speed and the modes are computed once. Order
//! line k crosses mode f once, at rpm = 60·f/k; the critical speeds are those crossings that
//! lie inside the range.
//!
//! - [`SpeedRange`]: `LO:HI:STEP` \[rpm\], the range searched and the grid the lines are drawn on.
//! - [`campbell`]: the [`Campbell`] diagram of a parameter set: [`ModeLine`]s, [`OrderLine`]s,
//!   [`CriticalSpeed`]s sorted by speed.
//! - [`attach_response`]: the order amplitude of a speed-sweep dataset at each critical speed.
//! - [`write_critical_speeds`]: `critical_speeds.parquet`, a unit on every column.

use std::path::Path;
use std::sync::Arc;

use anyhow::{anyhow, bail, Context};
use arrow::array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow::datatypes::DataType;
use drivesweep_model::modes::Modes;
use drivesweep_model::orders::{column_name, signal_index, Order, OrderList, SIGNALS};
use drivesweep_model::params::Params;

use crate::dataset::layout::part_files;
use crate::dataset::read::{
    analysed_status, f64_col, for_each_dataset_batch, get, read_sweep_yaml, str_col,
};
use crate::dataset::sink::{unit_field, write_table, Table};

/// Most speeds a [`SpeedRange`] may hold.
pub(crate) const MAX_SPEEDS: usize = 100_000;

/// The default speed range, `500:4000:10` \[rpm\].
pub const DEFAULT_SPEEDS: &str = "500:4000:10";

/// A range of shaft speeds LO ≤ rpm ≤ HI, sampled every STEP \[rpm\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedRange {
    /// Lowest speed LO \[rpm\], > 0.
    pub lo_rpm: f64,
    /// Highest speed HI \[rpm\], > LO.
    pub hi_rpm: f64,
    /// Spacing STEP of the speeds the lines are sampled at \[rpm\], > 0.
    pub step_rpm: f64,
}

impl Default for SpeedRange {
    /// 500 to 4000 rpm every 10 rpm.
    fn default() -> Self {
        SpeedRange {
            lo_rpm: 500.0,
            hi_rpm: 4000.0,
            step_rpm: 10.0,
        }
    }
}

impl SpeedRange {
    /// Parses `LO:HI:STEP` \[rpm\]; an error says the form and what is allowed.
    pub fn parse(text: &str) -> Result<SpeedRange, String> {
        let form = format!(
            "expected LO:HI:STEP in rpm with LO > 0, HI > LO, STEP > 0 and at most {MAX_SPEEDS} \
             speeds, e.g. {DEFAULT_SPEEDS}"
        );
        let parts: Vec<&str> = text.split(':').map(str::trim).collect();
        let [lo, hi, step] = parts[..] else {
            return Err(format!("`{text}`: {form}"));
        };
        let num = |what: &str, s: &str| match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!(
                "`{text}`: {what} `{s}` is not a finite number; {form}"
            )),
        };
        let r = SpeedRange {
            lo_rpm: num("LO", lo)?,
            hi_rpm: num("HI", hi)?,
            step_rpm: num("STEP", step)?,
        };
        r.check().map_err(|e| format!("`{text}`: {e}; {form}"))?;
        Ok(r)
    }

    /// Checks LO > 0, HI > LO, STEP > 0 and at most [`MAX_SPEEDS`] speeds.
    pub fn check(&self) -> Result<(), String> {
        let SpeedRange {
            lo_rpm: lo,
            hi_rpm: hi,
            step_rpm: step,
        } = *self;
        if !(lo > 0.0 && lo.is_finite()) {
            return Err(format!("LO = {lo} rpm is not above 0"));
        }
        if !(hi > lo && hi.is_finite()) {
            return Err(format!("HI = {hi} rpm is not above LO = {lo} rpm"));
        }
        if !(step > 0.0 && step.is_finite()) {
            return Err(format!("STEP = {step} rpm is not above 0"));
        }
        let n = (hi - lo) / step;
        if n + 1.0 > MAX_SPEEDS as f64 {
            return Err(format!(
                "{:.0} speeds from {lo} to {hi} rpm every {step} rpm, more than {MAX_SPEEDS}",
                n.floor() + 1.0
            ));
        }
        Ok(())
    }

    /// The sampled speeds \[rpm\]: LO, LO + STEP, … up to HI, HI always the last.
    pub fn speeds(&self) -> Vec<f64> {
        // a speed within a millionth of a step of HI is HI
        let n = ((self.hi_rpm - self.lo_rpm) / self.step_rpm + 1e-6).floor() as usize;
        let mut v: Vec<f64> = (0..=n)
            .map(|i| self.lo_rpm + i as f64 * self.step_rpm)
            .filter(|s| *s < self.hi_rpm - 1e-6 * self.step_rpm)
            .collect();
        v.push(self.hi_rpm);
        v
    }

    /// Whether `rpm` lies inside LO ≤ rpm ≤ HI.
    pub fn contains(&self, rpm: f64) -> bool {
        (self.lo_rpm..=self.hi_rpm).contains(&rpm)
    }
}

/// One natural frequency of the diagram (the same at every speed).
#[derive(Debug, Clone, PartialEq)]
pub struct ModeLine {
    /// Mode number, 1-based as `sweep modes` prints it (mode 1 the rigid-body rotation).
    pub mode: usize,
    /// The mode in engineering words ([`Modes::label`]), e.g. `driveline torsion 1`.
    pub label: String,
    /// Natural frequency \[Hz\].
    pub frequency_hz: f64,
    /// The dominant degrees of freedom with their kinetic-energy shares ([`Modes::describe`]).
    pub dofs: String,
}

/// One order line f = k·rpm/60.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderLine {
    /// The order as the user named it.
    pub order: Order,
    /// The order as a multiple k of the shaft speed \[-\].
    pub value: f64,
}

impl OrderLine {
    /// The line's frequency at `rpm` \[Hz\]: k·rpm/60.
    pub fn frequency_hz(&self, rpm: f64) -> f64 {
        self.value * rpm / 60.0
    }
}

/// One critical speed: where an order line crosses a mode.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalSpeed {
    /// Mode number, 1-based ([`ModeLine::mode`]).
    pub mode: usize,
    /// The mode's label ([`ModeLine::label`]).
    pub label: String,
    /// The mode's natural frequency \[Hz\].
    pub frequency_hz: f64,
    /// The order.
    pub order: Order,
    /// The order as a multiple k of the shaft speed \[-\].
    pub order_value: f64,
    /// The crossing's shaft speed 60·f/k \[rpm\].
    pub rpm: f64,
    /// The order amplitude of the chosen signal at the dataset row nearest in speed, in the
    /// signal's unit ([`attach_response`]); `None` without a dataset or without a row within
    /// one speed step.
    pub response: Option<f64>,
}

/// A Campbell diagram: modes, orders, their crossings in a speed range.
#[derive(Debug, Clone)]
pub struct Campbell {
    /// The speed range searched.
    pub range: SpeedRange,
    /// The elastic modes, ascending (rigid-body modes, below
    /// `drivesweep_model::modes::RIGID_BODY_HZ`, left out).
    pub modes: Vec<ModeLine>,
    /// The order lines, in the order given.
    pub orders: Vec<OrderLine>,
    /// Every crossing inside the range, sorted by speed (then by mode, then by order).
    pub critical: Vec<CriticalSpeed>,
    /// The case's operating speed `speed_rpm` \[rpm\].
    pub operating_rpm: f64,
}

/// The Campbell diagram of the modes `m` of the parameter set `p`, for `orders` over `range`;
/// `fluct` and `mesh` take their values from `p.fluct_order` and `p.pinion_teeth`.
pub fn campbell(p: &Params, m: &Modes, orders: &OrderList, range: SpeedRange) -> Campbell {
    let modes: Vec<ModeLine> = (0..m.frequencies_hz.len())
        .filter(|&i| !m.is_rigid(i))
        .map(|i| ModeLine {
            mode: i + 1,
            label: m.label(i),
            frequency_hz: m.frequencies_hz[i],
            dofs: m.describe(i),
        })
        .collect();
    let orders: Vec<OrderLine> = orders
        .orders()
        .iter()
        .map(|o| OrderLine {
            order: *o,
            value: o.value_of(p.fluct_order, p.pinion_teeth),
        })
        .collect();
    let critical = critical_speeds(&modes, &orders, range);
    Campbell {
        range,
        modes,
        orders,
        critical,
        operating_rpm: p.speed_rpm,
    }
}

/// Every crossing rpm = 60·f/k of an order line with a mode inside `range`, sorted by speed.
/// An order of value 0 (a `fluct_order` of 0: no ripple) crosses nothing.
pub(crate) fn critical_speeds(
    modes: &[ModeLine],
    orders: &[OrderLine],
    range: SpeedRange,
) -> Vec<CriticalSpeed> {
    let mut out = Vec::new();
    for ml in modes {
        for ol in orders {
            if ol.value.is_nan() || ol.value <= 0.0 {
                continue;
            }
            let rpm = 60.0 * ml.frequency_hz / ol.value;
            if range.contains(rpm) {
                out.push(CriticalSpeed {
                    mode: ml.mode,
                    label: ml.label.clone(),
                    frequency_hz: ml.frequency_hz,
                    order: ol.order,
                    order_value: ol.value,
                    rpm,
                    response: None,
                });
            }
        }
    }
    out.sort_by(|a, b| {
        a.rpm
            .total_cmp(&b.rpm)
            .then(a.mode.cmp(&b.mode))
            .then(a.order_value.total_cmp(&b.order_value))
    });
    out
}

/// The response of [`attach_response`]: which signal, its unit, how many crossings got one.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// The signal's name, e.g. `support_accel_y`.
    pub signal: &'static str,
    /// The signal's unit, e.g. `m/s²`.
    pub unit: &'static str,
    /// Crossings that lie within one speed step of a dataset row.
    pub matched: usize,
    /// Rows analysed from the dataset: status `ok`, or `transient` in a fixed-mode sweep.
    pub rows: usize,
}

/// Sets [`CriticalSpeed::response`] from a speed-sweep dataset `dir` (made by `sweep run`):
/// for each crossing, the amplitude of `signal` at the crossing's order (column
/// `<signal>_o<token>_<unit suffix>`) in the analysed row (`ok`, or `transient` in a
/// fixed-mode sweep) nearest in `speed_rpm`, when that row is within one speed step of the
/// dataset (the spacing of its speeds around the crossing).
///
/// Errors: an unknown signal (the known ones listed), a folder without parts, a dataset without
/// a `speed_rpm` column or with two rows at one speed (other parameters varied too), or without
/// the order column of a crossing (named, with the orders the dataset has).
pub fn attach_response(
    critical: &mut [CriticalSpeed],
    dir: &Path,
    signal: &str,
) -> anyhow::Result<Response> {
    let s = signal_index(signal).ok_or_else(|| {
        anyhow!(
            "unknown signal `{signal}`; the signals are {}",
            SIGNALS.map(|s| s.name).join(", ")
        )
    })?;
    let sig = &SIGNALS[s];
    let parts = part_files(dir)?;
    if parts.is_empty() {
        bail!(
            "{}: no points/part-*.parquet files (a dataset written by `sweep run`)",
            dir.display()
        );
    }
    // the order columns needed, one per order that crosses a mode
    let mut needed: Vec<String> = Vec::new();
    for c in critical.iter() {
        let name = column_name(sig, &c.order);
        if !needed.contains(&name) {
            needed.push(name);
        }
    }
    // `ok` rows, or `transient` ones of a fixed-mode sweep (a folder without its sweep.yaml,
    // a dataset made by hand, is read as a periodic one)
    let analysed = if dir.join("sweep.yaml").exists() {
        analysed_status(&read_sweep_yaml(dir)?)
    } else {
        "ok"
    };
    let mut speeds: Vec<f64> = Vec::new();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); needed.len()];
    let mut checked = false;
    // a continuation sweep's rows of its first branch (docs/model.md §7e): one row a speed
    let mut first_branch: Option<String> = None;
    for_each_dataset_batch(dir, "campbell", |b| {
        if !checked {
            let schema = b.schema();
            if schema.field_with_name("speed_rpm").is_err() {
                bail!(
                    "{}: no column `speed_rpm`; --with takes a speed sweep (a design varying \
                     speed_rpm, e.g. sweeps/speed-sweep.yaml)",
                    dir.display()
                );
            }
            for name in &needed {
                if schema.field_with_name(name).is_err() {
                    let prefix = format!("{}_o", sig.name);
                    let have: Vec<String> = schema
                        .fields()
                        .iter()
                        .filter_map(|f| f.name().strip_prefix(&prefix))
                        .filter_map(|rest| rest.strip_suffix(&format!("_{}", sig.suffix)))
                        .map(str::to_string)
                        .collect();
                    bail!(
                        "{}: no column `{name}`: the dataset was written without that order of \
                         {}{}",
                        dir.display(),
                        sig.name,
                        if have.is_empty() {
                            " (it has no order columns of that signal at all)".to_string()
                        } else {
                            format!(" (its orders: {})", have.join(", "))
                        }
                    );
                }
            }
            checked = true;
        }
        let speed = f64_col(b, "speed_rpm")?;
        let status = str_col(b, "status")?;
        let cols = needed
            .iter()
            .map(|n| f64_col(b, n))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let branch = b
            .column_by_name("branch")
            .and_then(|c| c.as_any().downcast_ref::<StringArray>());
        for i in 0..b.num_rows() {
            if let Some(br) = branch.filter(|br| !arrow::array::Array::is_null(*br, i)) {
                let first = first_branch.get_or_insert_with(|| br.value(i).to_string());
                if br.value(i) != first {
                    continue;
                }
            }
            if status.value(i) != analysed {
                continue;
            }
            speeds.push(get(speed, i));
            for (v, c) in values.iter_mut().zip(&cols) {
                v.push(get(c, i));
            }
        }
        Ok(())
    })
    .with_context(|| format!("reading the dataset {}", dir.display()))?;
    let rows = speeds.len();
    // rows sorted by speed
    let mut idx: Vec<usize> = (0..rows).filter(|&i| speeds[i].is_finite()).collect();
    idx.sort_by(|&a, &b| speeds[a].total_cmp(&speeds[b]));
    for w in idx.windows(2) {
        if speeds[w[0]] == speeds[w[1]] {
            bail!(
                "{}: two rows at {} rpm; --with takes a speed sweep that varies speed_rpm \
                 alone",
                dir.display(),
                speeds[w[0]]
            );
        }
    }
    if idx.len() < 2 {
        bail!(
            "{}: {} row(s) with status {analysed}; a speed sweep needs at least two speeds",
            dir.display(),
            idx.len()
        );
    }
    let sorted: Vec<f64> = idx.iter().map(|&i| speeds[i]).collect();
    let mut matched = 0;
    for c in critical.iter_mut() {
        c.response = None;
        let Some(k) = nearest_within_step(&sorted, c.rpm) else {
            continue;
        };
        let col = needed
            .iter()
            .position(|n| *n == column_name(sig, &c.order))
            .expect("every crossing's column is needed");
        let v = values[col][idx[k]];
        if v.is_finite() {
            c.response = Some(v);
            matched += 1;
        }
    }
    Ok(Response {
        signal: sig.name,
        unit: sig.unit,
        matched,
        rows,
    })
}

/// Index of the speed of `sorted` (ascending, at least two, distinct) nearest `rpm`, when it is
/// within one step: the spacing of the two speeds around `rpm`, or of the two end speeds
/// outside them.
pub(crate) fn nearest_within_step(sorted: &[f64], rpm: f64) -> Option<usize> {
    let n = sorted.len();
    if n < 2 || !rpm.is_finite() {
        return None;
    }
    let upper = sorted.partition_point(|s| *s < rpm).clamp(1, n - 1);
    let (a, b) = (upper - 1, upper);
    let step = sorted[b] - sorted[a];
    let k = if (rpm - sorted[a]).abs() <= (sorted[b] - rpm).abs() {
        a
    } else {
        b
    };
    ((sorted[k] - rpm).abs() <= step).then_some(k)
}

/// Writes the table of critical speeds to `path` (`critical_speeds.parquet`): mode (uint64), label, frequency_hz
/// \[Hz\], order (text), order_value \[-\], rpm \[rpm\], and `response` (in `response_unit`)
/// when given; each column's unit in its Arrow field metadata `unit`, the file's metadata
/// `metadata`; written to `<path>.partial`, flushed to disk and renamed when complete.
pub fn write_critical_speeds(
    path: &Path,
    critical: &[CriticalSpeed],
    response_unit: Option<&str>,
    metadata: &[(String, String)],
) -> anyhow::Result<()> {
    let field = unit_field;
    let mut fields = vec![
        field("mode", DataType::UInt64, false, "-"),
        field("label", DataType::Utf8, false, "-"),
        field("frequency_hz", DataType::Float64, false, "Hz"),
        field("order", DataType::Utf8, false, "-"),
        field("order_value", DataType::Float64, false, "-"),
        field("rpm", DataType::Float64, false, "rpm"),
    ];
    let mut arrays: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from_iter_values(
            critical.iter().map(|c| c.mode as u64),
        )),
        Arc::new(StringArray::from_iter_values(
            critical.iter().map(|c| c.label.as_str()),
        )),
        Arc::new(Float64Array::from_iter_values(
            critical.iter().map(|c| c.frequency_hz),
        )),
        Arc::new(StringArray::from_iter_values(
            critical.iter().map(|c| c.order.text()),
        )),
        Arc::new(Float64Array::from_iter_values(
            critical.iter().map(|c| c.order_value),
        )),
        Arc::new(Float64Array::from_iter_values(
            critical.iter().map(|c| c.rpm),
        )),
    ];
    if let Some(unit) = response_unit {
        fields.push(field("response", DataType::Float64, true, unit));
        arrays.push(Arc::new(Float64Array::from(
            critical.iter().map(|c| c.response).collect::<Vec<_>>(),
        )));
    }
    let table = Table::new(fields, metadata).metadata_in_file_only();
    let batch = RecordBatch::try_new(table.schema()?, arrays)?;
    write_table(path, &table, &batch)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use drivesweep_model::modes::modes;

    fn default_diagram(speeds: &str) -> Campbell {
        let p = Params::default();
        let m = modes(&p).unwrap();
        campbell(
            &p,
            &m,
            &OrderList::default(),
            SpeedRange::parse(speeds).unwrap(),
        )
    }

    #[test]
    fn speed_ranges_parse_and_refuse_with_the_form() {
        let r = SpeedRange::parse("500:4000:10").unwrap();
        assert_eq!(r, SpeedRange::default());
        let s = r.speeds();
        assert_eq!(s.len(), 351);
        assert_eq!((s[0], s[350]), (500.0, 4000.0));
        // HI off the grid is still the last speed
        assert_eq!(
            SpeedRange::parse("100:205:50").unwrap().speeds(),
            [100.0, 150.0, 200.0, 205.0]
        );
        assert_eq!(
            SpeedRange::parse("1:100000:1").unwrap().speeds().len(),
            MAX_SPEEDS
        );
        for bad in [
            "0:4000:10",
            "-5:4000:10",
            "500:500:10",
            "500:400:10",
            "500:4000:0",
            "500:4000:-1",
            "500:4000",
            "500:4000:10:1",
            "a:4000:10",
            "500:inf:10",
            "1:100001:1",
        ] {
            let e = SpeedRange::parse(bad).unwrap_err();
            assert!(e.contains("LO:HI:STEP"), "{bad}: {e}");
        }
    }

    #[test]
    fn every_crossing_in_range_and_none_outside() {
        let d = default_diagram("500:4000:10");
        // brute force: each (mode, order) pair once, on the sampled grid
        let speeds = d.range.speeds();
        let mut expected = 0;
        for ml in &d.modes {
            for ol in &d.orders {
                let g = |s: f64| ol.frequency_hz(s) - ml.frequency_hz;
                let crosses = speeds.windows(2).any(|w| g(w[0]) <= 0.0 && g(w[1]) >= 0.0);
                if crosses {
                    expected += 1;
                    let c = d
                        .critical
                        .iter()
                        .find(|c| c.mode == ml.mode && c.order == ol.order)
                        .unwrap_or_else(|| panic!("mode {} order {:?}", ml.mode, ol.order));
                    assert!(d.range.contains(c.rpm));
                }
            }
        }
        assert_eq!(d.critical.len(), expected);
        for c in &d.critical {
            let f = c.rpm * c.order_value / 60.0;
            assert!((f / c.frequency_hz - 1.0).abs() < 1e-12, "{c:?}");
        }
        assert!(d.critical.windows(2).all(|w| w[0].rpm <= w[1].rpm));
        assert!(d.modes.iter().all(|m| m.frequency_hz >= 0.5));
    }

    #[test]
    fn nearest_row_only_within_one_step() {
        let s = [500.0, 550.0, 600.0];
        assert_eq!(nearest_within_step(&s, 510.0), Some(0));
        assert_eq!(nearest_within_step(&s, 580.0), Some(2));
        assert_eq!(nearest_within_step(&s, 640.0), Some(2));
        assert_eq!(nearest_within_step(&s, 651.0), None);
        assert_eq!(nearest_within_step(&s, 449.0), None);
        assert_eq!(nearest_within_step(&s, 455.0), Some(0));
        assert_eq!(nearest_within_step(&[500.0], 500.0), None);
    }
}
