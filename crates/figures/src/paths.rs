//! The speed paths of a sweep dataset, read once for the figures of a speed sweep: the response
//! curve ([`crate::branches`]), the Poincaré bifurcation diagram ([`crate::bifurcation`]) and
//! the instability chart ([`crate::stability`]); and what those three figures share (the
//! branch colours, the markers, the legend strip, the panel grid).
//!
//! A *path* is one line through speed: the rows of one `path` value of a continuation sweep, or,
//! without that column, the rows of one combination of the other varied variables (a full
//! factorial's levels; a sweep of `speed_rpm` alone is one path). A path of fewer than two
//! distinct speeds is no path (a random design's rows each have their own combination). Each
//! path holds one *branch* per direction it was followed (`branch` = `up` or `down`), or one
//! unnamed branch without that column.
//!
//! Every column beyond `speed_rpm`, the measure and `status` is optional: `floquet_max_abs`,
//! `floquet_kind`, `branch`, `path`, `jump`, `poincare_dtheta_p_rad_s`. A missing column reads
//! as null everywhere, and the figure that needs it is not drawn.

use std::path::{Path, PathBuf};

use anyhow::Context;
use arrow::array::{Array, ArrayRef, AsArray, BooleanArray, Float64Array, RecordBatch};
use arrow::array::{StringArray, UInt64Array};
use arrow::datatypes::{DataType, Float64Type};
use drivesweep_sweep::sweep_variables;
use drivesweep_sweep::{analysed_status, for_each_dataset_batch, get, read_sweep_yaml};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::style::{tick, PALETTE};

/// The speed variable's column \[rpm\].
pub const SPEED: &str = "speed_rpm";

/// The Poincaré-section column: θP' − Ω at the start of each shaft period \[rad/s\].
pub const POINCARE: &str = "poincare_dtheta_p_rad_s";

/// Most paths drawn, one panel each (spread evenly over the paths when there are more).
pub const MAX_PATHS: usize = 6;

/// The direction a continuation followed the speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Branch {
    /// Speed increasing (`branch` = `up`).
    Up,
    /// Speed decreasing (`branch` = `down`).
    Down,
}

/// What a row's motion is, from its `status` and `floquet_max_abs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// A periodic orbit of the analysed status (`ok`; `transient` in a fixed-mode sweep) whose
    /// largest Floquet multiplier modulus is at most 1 or was not computed.
    Stable,
    /// A periodic orbit that is unstable: status `unstable`, or `floquet_max_abs` > 1.
    Unstable,
    /// Status `quasi_periodic` (the measure is that of the last window).
    QuasiPeriodic,
    /// Status `chaotic` (the measure is that of the last window).
    Chaotic,
    /// Status `not_settled` (the measure is that of the last window).
    NotSettled,
    /// Anything else (`diverged`, `implausible`, `invalid`, …): not drawn.
    Other,
}

impl State {
    /// Whether the row is a periodic orbit (stable or not).
    pub fn periodic(self) -> bool {
        matches!(self, State::Stable | State::Unstable)
    }

    /// Whether the row's motion is not periodic (quasi-periodic, chaotic, not settled).
    pub fn non_periodic(self) -> bool {
        matches!(
            self,
            State::QuasiPeriodic | State::Chaotic | State::NotSettled
        )
    }

    /// The state of a row of status `status` and largest multiplier modulus `mu` \[-\] (NaN
    /// when not computed); `analysed` is the dataset's analysed status (`ok` or `transient`).
    pub fn of(status: &str, mu: f64, analysed: &str) -> State {
        match status {
            "unstable" => State::Unstable,
            s if s == analysed => {
                if mu > 1.0 {
                    State::Unstable
                } else {
                    State::Stable
                }
            }
            "quasi_periodic" => State::QuasiPeriodic,
            "chaotic" => State::Chaotic,
            "not_settled" => State::NotSettled,
            _ => State::Other,
        }
    }
}

/// How the leading Floquet multiplier sits (`floquet_kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloquetKind {
    /// Real positive (`fold`): the multiplier leaves the unit circle at +1.
    Fold,
    /// Real negative (`period_doubling`): at −1.
    PeriodDoubling,
    /// A complex pair (`neimark_sacker`).
    NeimarkSacker,
}

impl FloquetKind {
    /// The kind named `text`, `None` for anything else.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "fold" => Some(FloquetKind::Fold),
            "period_doubling" => Some(FloquetKind::PeriodDoubling),
            "neimark_sacker" => Some(FloquetKind::NeimarkSacker),
            _ => None,
        }
    }

    /// A short tag for a chart cell: `F`, `PD`, `NS`.
    pub fn tag(self) -> &'static str {
        match self {
            FloquetKind::Fold => "F",
            FloquetKind::PeriodDoubling => "PD",
            FloquetKind::NeimarkSacker => "NS",
        }
    }
}

/// One row of the dataset, as the speed figures need it.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Shaft speed \[rpm\].
    pub speed: f64,
    /// The other varied variables' values, in the order of [`SpeedRows::others`] (their units).
    pub others: Vec<f64>,
    /// The `path` column, `None` where null or absent.
    pub path: Option<u64>,
    /// The `branch` column, `None` where null or absent.
    pub branch: Option<Branch>,
    /// What the motion is.
    pub state: State,
    /// The chosen measure, in its unit (NaN where null).
    pub value: f64,
    /// `floquet_max_abs` \[-\], NaN where null or absent.
    pub mu: f64,
    /// `floquet_kind`, `None` where null or absent.
    pub kind: Option<FloquetKind>,
    /// `jump`, false where null or absent.
    pub jump: bool,
}

/// A varied parameter: its name and unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Parameter name.
    pub name: String,
    /// Unit.
    pub unit: String,
}

/// One path through speed: its rows and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct PathGroup {
    /// The panel title, e.g. `path 2: alpha1_deg = 3 °` (empty for the one path of a sweep of
    /// speed alone without a `path` column).
    pub label: String,
    /// Indices into [`SpeedRows::rows`].
    pub rows: Vec<usize>,
}

/// The rows of a dataset that varies `speed_rpm`.
#[derive(Debug, Clone)]
pub struct SpeedRows {
    /// The varied variables other than `speed_rpm`.
    pub others: Vec<Variable>,
    /// Every row, in the dataset's order.
    pub rows: Vec<Row>,
    /// Whether some row has a finite `floquet_max_abs`.
    pub has_floquet: bool,
    /// Whether the dataset has the column `poincare_dtheta_p_rad_s`.
    pub has_poincare: bool,
    dir: PathBuf,
}

/// Why the reading of a random design without a `path` column stops at its first batch.
#[derive(Debug)]
struct NoPaths;

impl std::fmt::Display for NoPaths {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a random design without a `path` column has no speed path")
    }
}

impl std::error::Error for NoPaths {}

/// Column `name` of `b` cast to `ty`, `None` when the batch has no such column.
fn column_as(b: &RecordBatch, name: &str, ty: &DataType) -> anyhow::Result<Option<ArrayRef>> {
    match b.column_by_name(name) {
        None => Ok(None),
        Some(c) if c.data_type() == ty => Ok(Some(c.clone())),
        Some(c) => arrow::compute::cast(c, ty)
            .map(Some)
            .with_context(|| format!("column `{name}` is not {ty}")),
    }
}

/// A nullable typed view of an optional column.
fn view<A: Array + Clone + 'static>(c: &Option<ArrayRef>) -> Option<A> {
    c.as_ref()
        .and_then(|c| c.as_any().downcast_ref::<A>())
        .cloned()
}

/// Value `i` of an optional string column, `None` where null or absent.
fn text(c: &Option<StringArray>, i: usize) -> Option<&str> {
    c.as_ref().filter(|a| a.is_valid(i)).map(|a| a.value(i))
}

/// Value `i` of an optional float column, NaN where null or absent.
fn float(c: &Option<Float64Array>, i: usize) -> f64 {
    match c {
        Some(a) if a.is_valid(i) => a.value(i),
        _ => f64::NAN,
    }
}

impl SpeedRows {
    /// Reads the rows of the sweep dataset in `dir` with measure `measure` (a column name);
    /// `None` when `speed_rpm` is not one of its varied variables. A random design (not a full
    /// factorial) over speed and other variables without a `path` column has no path: its
    /// rows are left unread (none).
    pub fn read(dir: &Path, measure: &str) -> anyhow::Result<Option<Self>> {
        let cfg = read_sweep_yaml(dir)?;
        let vars = sweep_variables(&cfg)?;
        if !vars.iter().any(|v| v.name == SPEED) {
            return Ok(None);
        }
        let others: Vec<Variable> = vars
            .iter()
            .filter(|v| v.name != SPEED)
            .map(|v| Variable {
                name: v.name.clone(),
                unit: v.unit.clone(),
            })
            .collect();
        let analysed = analysed_status(&cfg);
        // a random design over speed and other variables has no path (each row its own
        // combination) unless a `path` column says otherwise: its rows are not held
        let may_have_paths =
            others.is_empty() || cfg["design_kind"].as_str() == Some("full_factorial");
        let mut rows = Vec::new();
        let mut has_poincare = false;
        let read = for_each_dataset_batch(dir, "speed figures", |b| {
            if !may_have_paths && b.column_by_name("path").is_none() {
                return Err(anyhow::Error::new(NoPaths));
            }
            has_poincare |= b.column_by_name(POINCARE).is_some();
            read_batch(b, &others, measure, analysed, &mut rows)
        });
        match read {
            Err(e) if e.downcast_ref::<NoPaths>().is_some() => rows.clear(),
            other => other?,
        }
        let has_floquet = rows.iter().any(|r| r.mu.is_finite());
        Ok(Some(SpeedRows {
            others,
            rows,
            has_floquet,
            has_poincare,
            dir: dir.to_path_buf(),
        }))
    }

    /// The paths drawn and how many paths there are: at most [`MAX_PATHS`], spread evenly over
    /// the paths ordered by `path` then by the other variables' values ([`spread`]).
    pub fn paths(&self) -> (Vec<PathGroup>, usize) {
        let mut keys: Vec<(u64, Vec<f64>, usize)> = self
            .rows
            .iter()
            .enumerate()
            .map(|(i, r)| (r.path.unwrap_or(u64::MAX), r.others.clone(), i))
            .collect();
        keys.sort_by(|a, b| {
            a.0.cmp(&b.0).then_with(|| {
                a.1.iter()
                    .zip(&b.1)
                    .map(|(x, y)| x.total_cmp(y))
                    .find(|o| o.is_ne())
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
        });
        let same = |a: &(u64, Vec<f64>, usize), b: &(u64, Vec<f64>, usize)| {
            a.0 == b.0
                && (a.0 != u64::MAX
                    || a.1
                        .iter()
                        .zip(&b.1)
                        .all(|(x, y)| x.to_bits() == y.to_bits()))
        };
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for (k, key) in keys.iter().enumerate() {
            if k > 0 && same(&keys[k - 1], key) {
                groups.last_mut().expect("a group is open").push(key.2);
            } else {
                groups.push(vec![key.2]);
            }
        }
        // a path goes through at least two speeds
        groups.retain(|g| {
            let first = self.rows[g[0]].speed;
            g.iter().any(|&i| self.rows[i].speed != first)
        });
        let total = groups.len();
        let shown = spread(total, MAX_PATHS)
            .into_iter()
            .map(|k| {
                let rows = std::mem::take(&mut groups[k]);
                PathGroup {
                    label: self.path_label(&self.rows[rows[0]]),
                    rows,
                }
            })
            .collect();
        (shown, total)
    }

    /// A path's title from one of its rows: `path 2: alpha1_deg = 3 °`.
    fn path_label(&self, r: &Row) -> String {
        let values: Vec<String> = self
            .others
            .iter()
            .zip(&r.others)
            .map(|(v, x)| {
                let unit = if v.unit.is_empty() || v.unit == "-" {
                    String::new()
                } else {
                    format!(" {}", v.unit)
                };
                format!("{} = {}{unit}", v.name, tick(x))
            })
            .collect();
        match r.path {
            Some(p) if values.is_empty() => format!("path {p}"),
            Some(p) => format!("path {p}: {}", values.join(", ")),
            None => values.join(", "),
        }
    }

    /// The branches present in the dataset, in the order `None`, up, down (only `[None]`
    /// without a `branch` column).
    pub fn branches(&self) -> Vec<Option<Branch>> {
        let mut out: Vec<Option<Branch>> = self.rows.iter().map(|r| r.branch).collect();
        out.sort();
        out.dedup();
        out
    }

    /// The rows of `path` on `branch`, in the order followed: speed increasing, or decreasing
    /// on a `down` branch.
    pub fn followed(&self, path: &PathGroup, branch: Option<Branch>) -> Vec<usize> {
        let mut out: Vec<usize> = path
            .rows
            .iter()
            .copied()
            .filter(|&i| self.rows[i].branch == branch)
            .collect();
        out.sort_by(|&a, &b| self.rows[a].speed.total_cmp(&self.rows[b].speed));
        if branch == Some(Branch::Down) {
            out.reverse();
        }
        out
    }

    /// The Poincaré sections \[rad/s\] of the rows with `wanted[i]` (a second pass over the
    /// dataset); empty for every other row, and for every row when the column is absent.
    pub fn poincare(&self, wanted: &[bool]) -> anyhow::Result<Vec<Vec<f64>>> {
        let mut out = vec![Vec::new(); self.rows.len()];
        let mut at = 0usize;
        for_each_dataset_batch(&self.dir, "bifurcation diagram", |b| {
            let n = b.num_rows();
            if let Some(c) = b.column_by_name(POINCARE) {
                for i in 0..n {
                    if wanted.get(at + i).copied().unwrap_or(false) {
                        out[at + i] = list_row(c, i)?;
                    }
                }
            }
            at += n;
            Ok(())
        })?;
        anyhow::ensure!(
            at == self.rows.len(),
            "the dataset changed while it was read ({at} rows, then {})",
            self.rows.len()
        );
        Ok(out)
    }
}

/// Row `i` of a list-of-floats column (a `List` or `LargeList` of any number type), empty
/// where null.
fn list_row(c: &ArrayRef, i: usize) -> anyhow::Result<Vec<f64>> {
    if c.is_null(i) {
        return Ok(Vec::new());
    }
    let values = if let Some(l) = c.as_list_opt::<i32>() {
        l.value(i)
    } else if let Some(l) = c.as_list_opt::<i64>() {
        l.value(i)
    } else {
        anyhow::bail!("column `{POINCARE}` is not a list of floats");
    };
    let values = arrow::compute::cast(&values, &DataType::Float64)
        .with_context(|| format!("column `{POINCARE}` is not a list of floats"))?;
    let f = values.as_primitive::<Float64Type>();
    Ok((0..f.len())
        .filter(|&k| f.is_valid(k))
        .map(|k| f.value(k))
        .collect())
}

/// Appends the rows of one batch.
fn read_batch(
    b: &RecordBatch,
    others: &[Variable],
    measure: &str,
    analysed: &str,
    rows: &mut Vec<Row>,
) -> anyhow::Result<()> {
    let f64_req = |name: &str| -> anyhow::Result<Float64Array> {
        view(&column_as(b, name, &DataType::Float64)?)
            .with_context(|| format!("no column `{name}`"))
    };
    let speed = f64_req(SPEED)?;
    let value = f64_req(measure)?;
    let other_cols = others
        .iter()
        .map(|v| f64_req(&v.name))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let status: StringArray =
        view(&column_as(b, "status", &DataType::Utf8)?).context("no column `status`")?;
    let mu: Option<Float64Array> = view(&column_as(b, "floquet_max_abs", &DataType::Float64)?);
    let kind: Option<StringArray> = view(&column_as(b, "floquet_kind", &DataType::Utf8)?);
    let branch: Option<StringArray> = view(&column_as(b, "branch", &DataType::Utf8)?);
    let path: Option<UInt64Array> = view(&column_as(b, "path", &DataType::UInt64)?);
    let jump: Option<BooleanArray> = view(&column_as(b, "jump", &DataType::Boolean)?);
    for i in 0..b.num_rows() {
        let m = float(&mu, i);
        let st = if status.is_valid(i) {
            status.value(i)
        } else {
            ""
        };
        rows.push(Row {
            speed: get(&speed, i),
            others: other_cols.iter().map(|c| get(c, i)).collect(),
            path: path.as_ref().filter(|a| a.is_valid(i)).map(|a| a.value(i)),
            branch: match text(&branch, i) {
                Some("up") => Some(Branch::Up),
                Some("down") => Some(Branch::Down),
                _ => None,
            },
            state: State::of(st, m, analysed),
            value: get(&value, i),
            mu: m,
            kind: text(&kind, i).and_then(FloquetKind::parse),
            jump: jump.as_ref().is_some_and(|a| a.is_valid(i) && a.value(i)),
        });
    }
    Ok(())
}

/// `m` indices out of `0..n` spread evenly, the first and the last included (all of them
/// when `n` ≤ `m`), ascending.
pub fn spread(n: usize, m: usize) -> Vec<usize> {
    if n <= m {
        return (0..n).collect();
    }
    if m <= 1 {
        return (0..m).collect();
    }
    (0..m)
        .map(|k| ((k * (n - 1)) as f64 / (m - 1) as f64).round() as usize)
        .collect()
}

/// The colour of a branch: blue for up (or no branch), red for down.
pub fn branch_colour(b: Option<Branch>) -> RGBColor {
    match b {
        Some(Branch::Down) => PALETTE[1],
        _ => PALETTE[0],
    }
}

/// Grid shape (rows, cols) of `n` panels, at most three across.
pub fn panel_grid(n: usize) -> (usize, usize) {
    let cols = n.clamp(1, 3);
    (n.div_ceil(cols).max(1), cols)
}

/// A marker of the speed figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    /// A line sample, solid or dashed.
    Line(RGBColor, bool),
    /// A filled dot (a stable orbit).
    Dot(RGBColor),
    /// A small filled dot (a Poincaré section).
    Speck(RGBColor),
    /// A hollow ring (an unstable orbit).
    Ring(RGBColor),
    /// A hollow square (quasi-periodic).
    Square(RGBColor),
    /// A cross (chaotic).
    Cross(RGBColor),
    /// A hollow diamond (not settled).
    Diamond(RGBColor),
    /// A filled triangle (a jump).
    Triangle(RGBColor),
    /// A hatched grey swatch (a chart cell without periodic motion).
    Hatched,
    /// A swatch of one colour (a chart cell).
    Swatch(RGBColor),
}

/// Evaluates `$body` with `$mk` bound to a function from a point (data coordinates of a chart,
/// or pixels of a drawing area) to the element of mark `$m` there (drawn in pixels around it);
/// one arm per mark, as each is an element of its own type.
macro_rules! with_marker {
    ($m:expr, |$mk:ident| $body:expr) => {{
        let edge = BLACK.mix(0.4).stroke_width(1);
        let hatch = BLACK.mix(0.45).stroke_width(1);
        let grey = RGBColor(205, 205, 205).filled();
        match $m {
            Mark::Line(c, false) => {
                let $mk = move |p| {
                    EmptyElement::at(p)
                        + PathElement::new(vec![(-10, 0), (10, 0)], c.stroke_width(2))
                };
                $body
            }
            Mark::Line(c, true) => {
                let $mk = move |p| {
                    EmptyElement::at(p)
                        + PathElement::new(vec![(-10, 0), (-5, 0)], c.stroke_width(2))
                        + PathElement::new(vec![(-1, 0), (3, 0)], c.stroke_width(2))
                        + PathElement::new(vec![(7, 0), (10, 0)], c.stroke_width(2))
                };
                $body
            }
            Mark::Dot(c) => {
                let $mk = move |p| EmptyElement::at(p) + Circle::new((0, 0), 3, c.filled());
                $body
            }
            Mark::Speck(c) => {
                let $mk = move |p| EmptyElement::at(p) + Circle::new((0, 0), 2, c.filled());
                $body
            }
            Mark::Ring(c) => {
                let $mk = move |p| EmptyElement::at(p) + Circle::new((0, 0), 4, c.stroke_width(1));
                $body
            }
            Mark::Square(c) => {
                let $mk = move |p| {
                    EmptyElement::at(p) + Rectangle::new([(-3, -3), (3, 3)], c.stroke_width(1))
                };
                $body
            }
            Mark::Cross(c) => {
                let $mk = move |p| EmptyElement::at(p) + Cross::new((0, 0), 4, c.stroke_width(1));
                $body
            }
            Mark::Diamond(c) => {
                let $mk = move |p| {
                    EmptyElement::at(p)
                        + PathElement::new(
                            vec![(0, -4), (4, 0), (0, 4), (-4, 0), (0, -4)],
                            c.stroke_width(1),
                        )
                };
                $body
            }
            Mark::Triangle(c) => {
                let $mk = move |p| EmptyElement::at(p) + TriangleMarker::new((0, 0), 5, c.filled());
                $body
            }
            Mark::Hatched => {
                let $mk = move |p| {
                    EmptyElement::at(p)
                        + Rectangle::new([(-8, -6), (8, 6)], grey)
                        + PathElement::new(vec![(-8, 6), (4, -6)], hatch)
                        + PathElement::new(vec![(-2, 6), (8, -4)], hatch)
                        + Rectangle::new([(-8, -6), (8, 6)], edge)
                };
                $body
            }
            Mark::Swatch(c) => {
                let $mk = move |p| {
                    EmptyElement::at(p)
                        + Rectangle::new([(-8, -6), (8, 6)], c.filled())
                        + Rectangle::new([(-8, -6), (8, 6)], edge)
                };
                $body
            }
        }
    }};
}

/// A chart of the speed figures: shaft speed \[rpm\] across, a float up.
pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws mark `m` at every point of `pts` (data coordinates) on chart `c`.
pub fn draw_marks<DB: DrawingBackend>(
    c: &mut Chart<'_, DB>,
    m: Mark,
    pts: &[(f64, f64)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    with_marker!(m, |mk| {
        c.draw_series(pts.iter().map(|&p| mk(p)))?;
    });
    Ok(())
}

/// The marker of a row's state on branch `b` (in its colour); `None` for [`State::Other`]. A
/// stable orbit followed down is a smaller dot, so that one followed up shows around it where
/// the two coincide.
pub fn state_mark(s: State, b: Option<Branch>) -> Option<Mark> {
    let c = branch_colour(b);
    match s {
        State::Stable if b == Some(Branch::Down) => Some(Mark::Speck(c)),
        State::Stable => Some(Mark::Dot(c)),
        State::Unstable => Some(Mark::Ring(c)),
        State::QuasiPeriodic => Some(Mark::Square(c)),
        State::Chaotic => Some(Mark::Cross(c)),
        State::NotSettled => Some(Mark::Diamond(c)),
        State::Other => None,
    }
}

/// The line width of branch `b` \[px\]: a branch followed down is drawn thinner, over the one
/// followed up.
pub fn branch_width(b: Option<Branch>) -> u32 {
    if b == Some(Branch::Down) {
        2
    } else {
        3
    }
}

/// A legend strip: each item's marker and text, left to right, wrapped onto a second line when
/// the first is full, on `area` (pixels from its top left).
pub fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[(Mark, String)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let width = area.dim_in_pixel().0 as i32;
    let style =
        TextStyle::from(("sans-serif", 13).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let (mut x, mut y) = (24, 12);
    for (m, label) in items {
        // a rough width: 7 px per character, the marker and a gap
        let w = 34 + 7 * label.chars().count() as i32;
        if x + w > width && x > 24 {
            x = 24;
            y += 20;
        }
        with_marker!(*m, |mk| {
            area.draw(&mk((x, y)))?;
        });
        area.draw(&Text::new(label.clone(), (x + 16, y), style.clone()))?;
        x += w;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_spread_evenly_ends_included() {
        assert_eq!(spread(4, 6), vec![0, 1, 2, 3]);
        assert_eq!(spread(11, 6), vec![0, 2, 4, 6, 8, 10]);
        assert_eq!(spread(20, 6), vec![0, 4, 8, 11, 15, 19]);
        assert_eq!(spread(7, 1), vec![0]);
        assert!(spread(0, 6).is_empty());
    }

    #[test]
    fn a_state_comes_from_the_status_and_the_multiplier() {
        assert_eq!(State::of("ok", 0.5, "ok"), State::Stable);
        assert_eq!(State::of("ok", f64::NAN, "ok"), State::Stable);
        assert_eq!(State::of("ok", 1.2, "ok"), State::Unstable);
        assert_eq!(State::of("unstable", 1.2, "ok"), State::Unstable);
        assert_eq!(State::of("transient", f64::NAN, "transient"), State::Stable);
        assert_eq!(State::of("transient", f64::NAN, "ok"), State::Other);
        assert_eq!(State::of("chaotic", f64::NAN, "ok"), State::Chaotic);
        assert_eq!(State::of("diverged", f64::NAN, "ok"), State::Other);
    }

    fn row(speed: f64, other: f64, path: Option<u64>, branch: Option<Branch>) -> Row {
        Row {
            speed,
            others: vec![other],
            path,
            branch,
            state: State::Stable,
            value: speed,
            mu: f64::NAN,
            kind: None,
            jump: false,
        }
    }

    fn rows(rows: Vec<Row>) -> SpeedRows {
        SpeedRows {
            others: vec![Variable {
                name: "alpha1_deg".into(),
                unit: "°".into(),
            }],
            rows,
            has_floquet: false,
            has_poincare: false,
            dir: PathBuf::new(),
        }
    }

    #[test]
    fn paths_group_by_the_path_column_or_the_other_levels() {
        // a factorial: two levels of alpha, three speeds each, interleaved
        let mut r = Vec::new();
        for s in [3.0, 1.0, 2.0] {
            for a in [0.5, 3.0] {
                r.push(row(s, a, None, None));
            }
        }
        let d = rows(r);
        let (p, total) = d.paths();
        assert_eq!(total, 2);
        assert_eq!(p[0].label, "alpha1_deg = 0.5 °");
        assert_eq!(p[1].label, "alpha1_deg = 3 °");
        let speeds: Vec<f64> = d
            .followed(&p[0], None)
            .iter()
            .map(|&i| d.rows[i].speed)
            .collect();
        assert_eq!(speeds, [1.0, 2.0, 3.0]);
        // random designs: every row its own combination, so no path
        let d = rows(
            (0..5)
                .map(|k| row(k as f64, k as f64 * 0.1, None, None))
                .collect(),
        );
        assert_eq!(d.paths().1, 0);
        // a continuation: the path column decides, down branches run backwards
        let mut r = Vec::new();
        for (s, b) in [
            (1.0, Branch::Up),
            (2.0, Branch::Up),
            (2.0, Branch::Down),
            (1.0, Branch::Down),
        ] {
            r.push(row(s, 1.0, Some(7), Some(b)));
        }
        let d = rows(r);
        let (p, total) = d.paths();
        assert_eq!(total, 1);
        assert_eq!(p[0].label, "path 7: alpha1_deg = 1 °");
        assert_eq!(d.branches(), [Some(Branch::Up), Some(Branch::Down)]);
        let down: Vec<f64> = d
            .followed(&p[0], Some(Branch::Down))
            .iter()
            .map(|&i| d.rows[i].speed)
            .collect();
        assert_eq!(down, [2.0, 1.0]);
    }
}
