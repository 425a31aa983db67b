//! The best designs of a sweep dataset, as `report.html` shows them and `explore.html`
//! highlights them: the [`TOP`] analysed points with the smallest value of a measure, ties
//! broken by two other measures then `point_id`, every value compared as shown ([`SIG`]
//! significant figures, [`engineering`]).

use std::path::Path;

use drivesweep_sweep::{check_measure, sweep_variables};
use drivesweep_sweep::{f64_col, for_each_dataset_batch, get, read_sweep_yaml, str_col, u64_col};
use drivesweep_sweep::{label, measure_unit};

/// Rows of the best-designs table of a sweep.
pub const TOP: usize = 10;

/// Significant figures of every number in the report's tables.
pub const SIG: usize = 4;

/// `v` to `sig` significant figures, as an engineer reads a table: plain decimals for
/// 1e-3 ≤ |v| < 1e5 (after rounding) with trailing zeros trimmed (`40`, `82.5`, `0.001`,
/// `12350`), scientific notation with a trimmed mantissa otherwise (`1.235e-4`, `1.235e6`);
/// `0` for zero of either sign, `—` for NaN or ±∞. The rounding is half-up on the shortest
/// decimal that reads back as `v` (what a configuration file says), so 0.00012345 gives
/// `1.235e-4` although its nearest `f64` lies just below.
pub fn engineering(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let shortest = format!("{:e}", v.abs());
    let (mantissa, exp) = shortest.split_once('e').expect("`{:e}` writes an exponent");
    let mut exp: i32 = exp.parse().expect("`{:e}` writes an integer exponent");
    let mut digits: Vec<u8> = mantissa
        .bytes()
        .filter(u8::is_ascii_digit)
        .map(|d| d - b'0')
        .collect();
    let sig = sig.max(1);
    if digits.len() > sig {
        let up = digits[sig] >= 5;
        digits.truncate(sig);
        if up {
            let mut i = sig;
            loop {
                if i == 0 {
                    digits.insert(0, 1);
                    digits.truncate(sig);
                    exp += 1;
                    break;
                }
                i -= 1;
                if digits[i] == 9 {
                    digits[i] = 0;
                } else {
                    digits[i] += 1;
                    break;
                }
            }
        }
    }
    while digits.len() > 1 && digits.last() == Some(&0) {
        digits.pop();
    }
    let text: String = digits.iter().map(|d| char::from(b'0' + d)).collect();
    let sign = if v < 0.0 { "-" } else { "" };
    if !(-3..5).contains(&exp) {
        let (lead, rest) = text.split_at(1);
        let point = if rest.is_empty() { "" } else { "." };
        return format!("{sign}{lead}{point}{rest}e{exp}");
    }
    if exp < 0 {
        let zeros = "0".repeat((-exp - 1) as usize);
        return format!("{sign}0.{zeros}{text}");
    }
    let whole = exp as usize + 1;
    if text.len() <= whole {
        format!("{sign}{text}{}", "0".repeat(whole - text.len()))
    } else {
        let (int, frac) = text.split_at(whole);
        format!("{sign}{int}.{frac}")
    }
}

/// `v` rounded to the [`SIG`] significant figures the tables show (NaN and ±∞ unchanged).
pub fn shown(v: f64) -> f64 {
    if v.is_finite() {
        engineering(v, SIG).parse().unwrap_or(v)
    } else {
        v
    }
}

/// A number for a table cell: [`engineering`] at [`SIG`] figures.
pub fn num(v: f64) -> String {
    engineering(v, SIG)
}

/// The measures that break ties of the ranking measure `ranking`, in order: the first two of
/// `reducer_torsion_deg`, `reducer_planar_m`, `support_accel_rms_ms2` (the paper's two
/// objectives and its support measure) that are not `ranking` itself. `point_id` comes last.
pub fn tie_breakers(ranking: &str) -> [&'static str; 2] {
    let mut it = [
        "reducer_torsion_deg",
        "reducer_planar_m",
        "support_accel_rms_ms2",
    ]
    .into_iter()
    .filter(|m| *m != ranking);
    [it.next().unwrap_or_default(), it.next().unwrap_or_default()]
}

/// One ok point offered to the best-designs table.
#[derive(Debug, Clone, PartialEq)]
struct Candidate {
    /// The ranking measure and its two tie-breakers, each rounded as shown ([`shown`]).
    key: [f64; 3],
    point_id: u64,
    variables: Vec<f64>,
    measures: Vec<f64>,
}

impl Candidate {
    /// The table's order: the shown ranking value, the shown tie-breakers, then `point_id`.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.key
            .iter()
            .zip(&other.key)
            .map(|(a, b)| a.total_cmp(b))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(self.point_id.cmp(&other.point_id))
    }
}

/// The [`TOP`] smallest candidates, kept sorted while the dataset streams past, and how many
/// points left out tie with the last kept one on the ranking measure.
#[derive(Debug, Default)]
struct Best {
    rows: Vec<Candidate>,
    /// Points outside `rows` whose shown ranking value equals that of `rows[TOP - 1]`.
    ties_beyond: u64,
}

impl Best {
    /// Offers one candidate. A point that ties with the last kept row and is dropped (now or
    /// later) is counted in `ties_beyond`: dropped points are never smaller than the last kept
    /// row, and its ranking value only decreases, so the count is exact whatever the order.
    fn offer(&mut self, c: Candidate) {
        if self.rows.len() == TOP && c.cmp(&self.rows[TOP - 1]).is_gt() {
            if c.key[0] == self.rows[TOP - 1].key[0] {
                self.ties_beyond += 1;
            }
            return;
        }
        let at = self.rows.partition_point(|b| b.cmp(&c).is_lt());
        self.rows.insert(at, c);
        if self.rows.len() > TOP {
            let dropped = self.rows.pop().expect("more than TOP rows");
            let last = self.rows[TOP - 1].key[0];
            if dropped.key[0] != last {
                self.ties_beyond = 0;
            } else {
                self.ties_beyond += 1;
            }
        }
    }

    /// The rank of each kept row, competition style: `1`, `=2`, `=2`, `4`, … A row is marked
    /// `=` when its shown ranking value equals that of another point, shown or not.
    fn ranks(&self) -> Vec<String> {
        let n = self.rows.len();
        let same = |i: usize, j: usize| self.rows[i].key[0] == self.rows[j].key[0];
        let mut out = Vec::with_capacity(n);
        let mut first = 0;
        for i in 0..n {
            if i > 0 && !same(i, i - 1) {
                first = i;
            }
            let tied = (i > 0 && same(i, i - 1))
                || (i + 1 < n && same(i, i + 1))
                || (i + 1 == n && self.ties_beyond > 0);
            out.push(format!("{}{}", if tied { "=" } else { "" }, first + 1));
        }
        out
    }
}

/// A sweep's best-designs table and its row counts.
pub struct TopPoints {
    /// The column labels of the table: `rank`, `point_id`, the variables and measures with units.
    pub header: Vec<String>,
    /// The table's cells, one row per best design, in rank order ([`num`] for numbers).
    pub rows: Vec<Vec<String>>,
    /// The `point_id` of each row, in rank order.
    pub point_ids: Vec<u64>,
    /// Points left out of the table that tie with its last row.
    pub ties_beyond: u64,
    /// Whether any shown row is marked as a tie.
    pub any_tie: bool,
    /// Rows read.
    pub read: u64,
    /// Rows that reached no periodic steady state, by status: `not_settled`,
    /// `quasi_periodic`, `chaotic` (left out of the table).
    pub unsettled: [(&'static str, u64); 3],
}

/// The `TOP` analysed points (`ok`, or `transient` in a fixed-mode sweep) with the smallest
/// value of measure `mi` (ties broken by [`tie_breakers`], then `point_id`; streamed, never all
/// held); rows of any other status (`not_settled`, `quasi_periodic`, `chaotic`,
/// `implausible`, `diverged`, `invalid`) are left out.
pub fn top_points(dir: &Path, mi: usize) -> anyhow::Result<TopPoints> {
    let cfg = read_sweep_yaml(dir)?;
    let vars = sweep_variables(&cfg)?;
    let names = drivesweep_model::MEASURE_NAMES;
    let ti = tie_breakers(names[mi]).map(|t| {
        names
            .iter()
            .position(|m| *m == t)
            .expect("tie-breakers are measures")
    });
    let mut best = Best::default();
    let analysed = drivesweep_sweep::analysed_status(&cfg);
    let mut read = 0u64;
    let mut unsettled = [("not_settled", 0u64), ("quasi_periodic", 0), ("chaotic", 0)];
    for_each_dataset_batch(dir, "sweep report", |b| {
        let ids = u64_col(b, "point_id")?;
        let status = str_col(b, "status")?;
        let vcols = vars
            .iter()
            .map(|v| f64_col(b, &v.name))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mcols = names
            .iter()
            .map(|m| f64_col(b, m))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for r in 0..b.num_rows() {
            read += 1;
            match status.value(r) {
                s if s == analysed => {}
                s => {
                    if let Some(c) = unsettled.iter_mut().find(|(label, _)| *label == s) {
                        c.1 += 1;
                    }
                    continue;
                }
            }
            let v = get(mcols[mi], r);
            if !v.is_finite() {
                continue;
            }
            best.offer(Candidate {
                key: [
                    shown(v),
                    shown(get(mcols[ti[0]], r)),
                    shown(get(mcols[ti[1]], r)),
                ],
                point_id: ids.value(r),
                variables: vcols.iter().map(|c| get(c, r)).collect(),
                measures: mcols.iter().map(|c| get(c, r)).collect(),
            });
        }
        Ok(())
    })?;
    let mut header = vec!["rank".to_string(), "point_id".to_string()];
    header.extend(vars.iter().map(|v| label(&v.name, &v.unit)));
    header.extend(names.iter().map(|m| label(m, measure_unit(m))));
    let ranks = best.ranks();
    let any_tie = ranks.iter().any(|r| r.starts_with('='));
    let rows = best
        .rows
        .iter()
        .zip(ranks)
        .map(|(c, rank)| {
            let mut r = vec![rank, c.point_id.to_string()];
            r.extend(c.variables.iter().map(|v| num(*v)));
            r.extend(c.measures.iter().map(|v| num(*v)));
            r
        })
        .collect();
    Ok(TopPoints {
        header,
        rows,
        point_ids: best.rows.iter().map(|c| c.point_id).collect(),
        ties_beyond: best.ties_beyond,
        any_tie,
        read,
        unsettled,
    })
}

/// The `point_id`s of the best designs of the sweep dataset in `dir` by `measure` (a name of
/// `drivesweep_model::MEASURE_NAMES`), in rank order: the rows `report.html`'s best-designs
/// table shows ([`top_points`]).
pub fn best_point_ids(dir: &Path, measure: &str) -> anyhow::Result<Vec<u64>> {
    Ok(top_points(dir, check_measure(measure)?)?.point_ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engineering_reads_like_an_engineers_table() {
        let e = |v| engineering(v, 4);
        assert_eq!(e(40.0), "40");
        assert_eq!(e(82.5), "82.5");
        assert_eq!(e(0.1), "0.1");
        assert_eq!(e(0.2959), "0.2959");
        assert_eq!(e(119.92), "119.9");
        assert_eq!(e(-4.566), "-4.566");
        assert_eq!(e(12345.6), "12350");
        assert_eq!(e(1e-3), "0.001");
        assert_eq!(e(0.00012345), "1.235e-4");
        assert_eq!(e(4.75e-7), "4.75e-7");
        assert_eq!(e(1234567.0), "1.235e6");
        assert_eq!(e(-2.0e8), "-2e8");
        // rounding decides the notation: 99999.7 is 1.000e5 at four figures
        assert_eq!(e(99_999.7), "1e5");
        assert_eq!(e(9.9996), "10");
        assert_eq!(e(1.0), "1");
        assert_eq!(e(0.00099996), "0.001");
        assert_eq!(e(0.0), "0");
        assert_eq!(e(-0.0), "0");
        assert_eq!(e(f64::NAN), "—");
        assert_eq!(e(f64::INFINITY), "—");
        assert_eq!(engineering(2.0 / 3.0, 2), "0.67");
        assert_eq!(engineering(2.0 / 3.0, 0), "0.7");
    }

    #[test]
    fn tie_breakers_leave_out_the_ranking_measure() {
        assert_eq!(
            tie_breakers("support_accel_rms_ms2"),
            ["reducer_torsion_deg", "reducer_planar_m"]
        );
        assert_eq!(
            tie_breakers("reducer_torsion_deg"),
            ["reducer_planar_m", "support_accel_rms_ms2"]
        );
        for m in drivesweep_model::MEASURE_NAMES {
            for t in tie_breakers(m) {
                assert!(drivesweep_model::MEASURE_NAMES.contains(&t) && t != m);
            }
        }
    }

    /// A candidate of ranking value `v`, first tie-breaker `t`, id `id`.
    fn cand(v: f64, t: f64, id: u64) -> Candidate {
        Candidate {
            key: [shown(v), shown(t), 0.0],
            point_id: id,
            variables: vec![id as f64],
            measures: vec![v, t],
        }
    }

    fn best_of(cands: &[Candidate]) -> Best {
        let mut b = Best::default();
        for c in cands {
            b.offer(c.clone());
        }
        b
    }

    #[test]
    fn ties_are_broken_by_the_next_measure_then_point_id_and_marked() {
        // Ranking values: 0.5 ×1, 0.7 ×3 (one differs only beyond the 4th figure), 0.9 ×10.
        let mut cands = vec![
            cand(0.7, 3.0, 11),
            cand(0.9, 1.0, 20),
            cand(0.700_000_01, 2.0, 12),
            cand(0.5, 9.0, 30),
            cand(0.7, 2.0, 10),
        ];
        cands.extend((0..10).map(|k| cand(0.9, 1.0, 40 + k)));
        let b = best_of(&cands);
        let ids: Vec<u64> = b.rows.iter().map(|c| c.point_id).collect();
        // 0.5 first; the three 0.7 by tie-breaker (2, 2, 3) then id; then the 0.9 by id
        assert_eq!(ids, [30, 10, 12, 11, 20, 40, 41, 42, 43, 44]);
        assert_eq!(
            b.ranks(),
            ["1", "=2", "=2", "=2", "=5", "=5", "=5", "=5", "=5", "=5"]
        );
        // 11 points at 0.9, six shown: five more tie with the last row
        assert_eq!(b.ties_beyond, 5);
        // the same table whatever order the dataset streams in
        for rot in 1..cands.len() {
            let mut c = cands.clone();
            c.rotate_left(rot);
            let r = best_of(&c);
            assert_eq!(r.rows, b.rows, "rotation {rot}");
            assert_eq!(r.ties_beyond, 5, "rotation {rot}");
            c.reverse();
            assert_eq!(best_of(&c).ties_beyond, 5, "reversed rotation {rot}");
        }
    }

    #[test]
    fn distinct_values_get_plain_ranks_and_no_ties_beyond() {
        let cands: Vec<_> = (0..15).map(|k| cand(1.0 + k as f64, 0.0, k)).collect();
        let b = best_of(&cands);
        assert_eq!(
            b.ranks(),
            (1..=10).map(|k| k.to_string()).collect::<Vec<_>>()
        );
        assert_eq!(b.ties_beyond, 0);
        // a tie only with a point outside the table still marks the last row
        let mut c = cands.clone();
        c.push(cand(10.0, 5.0, 99));
        let b = best_of(&c);
        assert_eq!(b.ranks().last().unwrap(), "=10");
        assert_eq!(b.ties_beyond, 1);
        // fewer points than TOP
        let b = best_of(&cands[..3]);
        assert_eq!(b.ranks(), ["1", "2", "3"]);
    }
}
