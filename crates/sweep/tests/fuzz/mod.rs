//! The generator of the fuzz test (`fuzz_inputs.rs`): the example study files of `sweeps/`
//! (and a few written here for the designs and keys the examples do not show), mutated by a
//! small deterministic PRNG into wrong types, NaN and infinities, huge, negative and zero
//! numbers, odd keys and names, deep nesting, aliases, duplicated keys, broken syntax and
//! their combinations.
//!
//! Each [`Input`] says which loader reads it and, when it is one value or key replaced in an
//! otherwise valid file, which line and key a rejection must name ([`Target`]).

use std::path::Path;

/// splitmix64: a whole stream from one `u64`, the same on every machine.
pub struct Rng(u64);

impl Rng {
    /// A stream seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `0..n` (`n` ≥ 1).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// True with probability `percent` / 100.
    pub fn percent(&mut self, percent: u64) -> bool {
        self.next_u64() % 100 < percent
    }

    /// One element of a non-empty slice.
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// Which loader chain reads a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// `sweep plan` / `sweep run`: sweep file, resolved plan, size check.
    Sweep,
    /// `sweep simulate`: case file, parameter set validated.
    Case,
    /// `sweep optimize`: optimisation file, resolved plan.
    Optimization,
}

impl Kind {
    /// Short name for reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Sweep => "sweep",
            Kind::Case => "case",
            Kind::Optimization => "optimize",
        }
    }
}

/// A valid file the mutations start from.
pub struct Seed {
    /// File name (or `extra:<what>` for the ones written here).
    pub name: String,
    /// Its loader.
    pub kind: Kind,
    /// Its text.
    pub text: String,
}

/// The kind of a study file from its top-level keys: `design` = sweep; `algorithm`,
/// `objectives`, `population`, `generations` = optimisation; otherwise a case (a flat mapping
/// of parameter names).
pub fn classify(text: &str) -> Kind {
    let top = |k: &str| {
        text.lines()
            .any(|l| l.starts_with(k) && l[k.len()..].starts_with(':'))
    };
    if top("design") {
        Kind::Sweep
    } else if ["algorithm", "objectives", "population", "generations"]
        .iter()
        .any(|k| top(k))
    {
        Kind::Optimization
    } else {
        Kind::Case
    }
}

/// Files for the designs, laws and keys the examples do not show.
const EXTRA: &[(&str, &str)] = &[
    (
        "extra:latin-hypercube",
        "name: lhs\nseed: 3\nbase: {torque_nm: 50, speed_rpm: 1500}\nsimulation: {dt_s: 1.0e-5, steady_tol: 1.0e-6, max_settle_periods: 40, window_periods: 1}\ndesign:\n  latin_hypercube:\n    samples: 64\n    variables:\n      flywheel_inertia_kgm2: {min: 0.1, max: 0.3}\n      backlash_mm: {min: 0.1, max: 0.2}\noutput: {dir: results/lhs, part_points: 16}\nlimits: {max_points: 1000}\n",
    ),
    (
        "extra:monte-carlo-laws",
        "name: laws\nseed: 11\nbase:\n  torque_nm: 50\n  speed_rpm: 1500\nsimulation:\n  dt_s: 1.0e-5\ndesign:\n  monte_carlo:\n    samples: 200\n    variables:\n      flywheel_inertia_kgm2: {normal: {mean: 0.2, sd: 0.02, min: 0.1, max: 0.3}}\n      mesh_damping_ratio: {truncated_normal: {mean: 0.1, sd: 0.02, min: 0.03, max: 0.17}}\n      backlash_mm: {triangular: {min: 0.1, mode: 0.15, max: 0.2}}\n      support_span_mm: {lognormal: {mu: 4.4, sigma: 0.05, min: 40, max: 120}}\n",
    ),
    (
        "extra:fixed-mode-factorial",
        "name: fixed\nseed: 1\nbase: {torque_nm: 50, speed_rpm: 1500}\nsimulation:\n  dt_s: 1.0e-5\n  periodic_steady_state: false\n  settle_s: 0.05\n  window_s: 0.05\ndesign:\n  full_factorial:\n    speed_rpm:\n      values: [1000, 1500, 2000]\n    backlash_mm: {min: 0.1, max: 0.2, levels: 2}\n",
    ),
    (
        "extra:sobol-plain",
        "name: sob\nseed: 0\ndesign:\n  sobol:\n    samples: 32\n    saltelli: false\n    variables:\n      axis_offset_mm: {min: 20, max: 60}\n",
    ),
    (
        "extra:optimize-every-key",
        "name: every-key\nalgorithm: paper\npopulation: 12\ngenerations: 5\nstall_generations: 3\nstall_tolerance: 1.0e-4\nseed: 4\nconvergence_tolerance: 1.0e-3\nvariables:\n  flywheel_inertia_kgm2: [0.1, 0.3]\n  backlash_mm: ~\nobjectives:\n  reducer_torsion_deg: 1\n  reducer_planar_m: ~\ncombine: worst\nbase:\n  fluct_torque_nm: 5\nsimulation: {dt_s: 1.0e-5, steady_tol: 1.0e-6}\noperating_points:\n  - {torque_nm: 50, speed_rpm: 1500}\n  - {torque_nm: 20, speed_rpm: 1500}\noperators:\n  elite_count: 1\n  mutated_count: 3\n  mutation_parents: tournament\n  crossover_eta: 2\n  crossover_probability: 1.0\n  mutation_eta: 20\n  mutation_probability: 0.25\n",
    ),
    (
        "extra:optimize-nsga2-operators",
        "algorithm: nsga2\npopulation: 8\ngenerations: 3\nvariables:\n  support_span_mm: [40, 120]\nobjectives: {mesh_force_amp_n: 2, reducer_planar_m: 1}\noperators: {crossover_eta: 15, mutation_probability: ~}\n",
    ),
    (
        "extra:case-flags",
        "torque_nm: 80\nspeed_rpm: 2000\nalpha2_deg: 1.0\nmesh_damping_in_backlash: false\nstiffness_from_geometry: true\n",
    ),
];

/// The example files of `root/sweeps` and the extra ones, each with its loader.
pub fn seeds(root: &Path) -> Vec<Seed> {
    let mut paths: Vec<_> = std::fs::read_dir(root.join("sweeps"))
        .expect("sweeps/ folder")
        .map(|e| e.expect("sweeps/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    paths.sort();
    let mut out: Vec<Seed> = paths
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).expect("an example file");
            Seed {
                name: p.file_name().unwrap().to_string_lossy().into_owned(),
                kind: classify(&text),
                text,
            }
        })
        .collect();
    out.extend(EXTRA.iter().map(|(name, text)| Seed {
        name: name.to_string(),
        kind: classify(text),
        text: text.to_string(),
    }));
    out
}

/// A scalar of the text: a mapping key or a value, with the key it belongs to.
#[derive(Debug, Clone)]
pub struct Site {
    /// Line index (0-based).
    pub line: usize,
    /// Byte range in the line.
    pub start: usize,
    /// End of the byte range.
    pub end: usize,
    /// A mapping key (else a value).
    pub is_key: bool,
    /// The key itself, or the key of the value (for a list item, the list's key).
    pub key: String,
    /// The enclosing key ("" at the top level).
    pub parent: String,
}

/// The keys and values of a YAML text written in the examples' style (block mappings, flow
/// mappings and lists on one line, `#` comments, no quotes).
pub fn sites(text: &str) -> Vec<Site> {
    let mut out = Vec::new();
    // (indent, key) of the block keys that open a nested block.
    let mut blocks: Vec<(usize, String)> = Vec::new();
    for (li, raw) in text.split('\n').enumerate() {
        let line = match raw.find(" #") {
            Some(i) => &raw[..i],
            None if raw.trim_start().starts_with('#') => "",
            None => raw,
        };
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        while blocks.last().is_some_and(|(i, _)| *i >= indent) {
            blocks.pop();
        }
        let block_parent = blocks.last().map(|(_, k)| k.clone()).unwrap_or_default();
        // Flow context: (bracket, key that opened it).
        let mut flow: Vec<(u8, String)> = Vec::new();
        let mut cur_key = String::new();
        let mut last_key_on_line: Option<String> = None;
        let mut has_value = false;
        let bytes = line.as_bytes();
        let mut i = indent;
        if line[i..].starts_with("- ") {
            i += 2;
        }
        let mut tok_start: Option<usize> = None;
        let parent_of = |flow: &[(u8, String)], depth_from_top: usize| -> String {
            if flow.len() > depth_from_top {
                flow[flow.len() - 1 - depth_from_top].1.clone()
            } else {
                block_parent.clone()
            }
        };
        while i <= bytes.len() {
            let c = bytes.get(i).copied();
            let is_colon = c == Some(b':') && matches!(bytes.get(i + 1), None | Some(b' '));
            let delim = matches!(c, None | Some(b'{' | b'}' | b'[' | b']' | b',')) || is_colon;
            if !delim {
                if tok_start.is_none() && c != Some(b' ') {
                    tok_start = Some(i);
                }
                i += 1;
                continue;
            }
            if let Some(s) = tok_start.take() {
                let tok = line[s..i].trim_end();
                let end = s + tok.len();
                if is_colon {
                    let parent = match flow.last() {
                        Some((b'{', k)) => k.clone(),
                        _ => block_parent.clone(),
                    };
                    out.push(Site {
                        line: li,
                        start: s,
                        end,
                        is_key: true,
                        key: tok.to_string(),
                        parent,
                    });
                    cur_key = tok.to_string();
                    last_key_on_line = Some(cur_key.clone());
                } else {
                    let (key, parent) = match flow.last() {
                        Some((b'[', k)) => (k.clone(), parent_of(&flow, 1)),
                        Some(_) => (cur_key.clone(), parent_of(&flow, 0)),
                        None => (cur_key.clone(), block_parent.clone()),
                    };
                    out.push(Site {
                        line: li,
                        start: s,
                        end,
                        is_key: false,
                        key,
                        parent,
                    });
                    has_value = true;
                }
            }
            match c {
                Some(b @ (b'{' | b'[')) => {
                    flow.push((b, cur_key.clone()));
                    has_value = true;
                }
                Some(b'}' | b']') => {
                    flow.pop();
                }
                _ => {}
            }
            i += 1;
        }
        if let (Some(k), false) = (last_key_on_line, has_value) {
            blocks.push((indent, k));
        }
    }
    out
}

/// Where a rejection must point: the line (1-based) range and the key.
#[derive(Debug, Clone)]
pub struct Target {
    /// First line the error may name.
    pub first_line: usize,
    /// Last line the error may name.
    pub last_line: usize,
    /// The key replaced, or the key of the value replaced.
    pub key: String,
    /// The enclosing key (also accepted as naming the place).
    pub parent: String,
}

/// One generated input.
pub struct Input {
    /// Index in the run.
    pub index: usize,
    /// Seed file name.
    pub seed: String,
    /// The loader that reads it.
    pub kind: Kind,
    /// The mutations applied, in order (class labels such as `value:huge`).
    pub labels: Vec<String>,
    /// The file's bytes (not always UTF-8).
    pub bytes: Vec<u8>,
    /// Set when the input is one value or key replaced in a valid file read by its own loader.
    pub target: Option<Target>,
}

impl Input {
    /// The mutation labels joined, for grouping.
    pub fn class(&self) -> String {
        self.labels.join("+")
    }
}

const TYPE_SWAPS: &[&str] = &[
    "\"text\"",
    "abc",
    "[1, 2]",
    "[]",
    "{a: 1}",
    "{}",
    "true",
    "false",
    "null",
    "~",
    "\"\"",
    "''",
    "!!binary aGVsbG8=",
    "!!str 5",
    "!custom 1",
    "!!float x",
    "2001-12-14",
    "yes",
    "'1.0'",
    "\"0.1\"",
];

const NON_FINITE: &[&str] = &[
    ".nan", ".NaN", "NaN", "nan", ".inf", "-.inf", "+.inf", ".Inf", "inf", "-inf", "infinity",
];

const HUGE: &[&str] = &[
    "1e308",
    "1.7976931348623157e308",
    "1e309",
    "-1e308",
    "1e30",
    "1.0e30",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "4294967296",
    "4294967295",
    "1e12",
    "1000000000000",
    "1e19",
    "123456789012345678901234567890",
];

const SMALL: &[&str] = &[
    "-1",
    "-1.0",
    "-0",
    "-0.0",
    "0",
    "0.0",
    "1e-320",
    "5e-324",
    "-1e-300",
    "-9223372036854775808",
    "-9223372036854775809",
    "1",
    "2",
    "0.5",
    "0x10",
    "0o17",
    "+5",
    "1_000",
    ".5",
    "1.",
    "-1e12",
];

const NAMES: &[&str] = &[
    "\"\"",
    "../..",
    "..",
    ".",
    "../escape",
    "a/b",
    "/tmp/abs",
    "/",
    "C:\\x",
    "name with spaces",
    "ñandú",
    "名前",
    "🚗💥",
    "\u{202e}evil",
    "a\u{200b}b",
    ".hidden",
    "-dash",
    "con",
    "a\\b",
    "\"a\\u0000b\"",
    "\"\\t\"",
    "\"a\\nb\"",
];

const ODD_KEYS: &[&str] = &[
    "\"\"",
    "''",
    "ñame",
    "名前",
    "🚗",
    "torque\u{200b}_nm",
    "\u{feff}name",
    "a/b",
    "../x",
    "..",
    "\"k \"",
    "[a, b]",
    "{a: 1}",
    "1",
    "true",
    "null",
    "~",
    "<<",
    "? x",
    "\"\\u0000\"",
    "-",
    "&anchor k",
];

/// Whole-file replacements.
const WHOLE: &[&str] = &[
    "",
    " ",
    "\n",
    "# only a comment\n",
    "---",
    "---\n...\n",
    "~",
    "null",
    "[]",
    "{}",
    "42",
    "\"text\"",
    "- a\n- b\n",
    "? a\n: b\n",
    "\u{feff}",
    "\t",
    "name:",
    ":",
    "&a *a",
    "!!map {}",
];

/// A value nested `depth` times, in one of several styles.
fn nested(style: usize, depth: usize) -> String {
    match style {
        0 => "[".repeat(depth),
        1 => format!("{}{}", "[".repeat(depth), "]".repeat(depth)),
        2 => "{".repeat(depth),
        3 => format!("{}1{}", "{a: ".repeat(depth), "}".repeat(depth)),
        4 => format!("{}1{}", "[{a: ".repeat(depth), "}]".repeat(depth)),
        _ => format!("{}{}", "- ".repeat(depth.min(20_000)), "1"),
    }
}

/// A block mapping nested `depth` levels below the current indentation.
fn nested_block(indent: usize, depth: usize) -> String {
    let mut s = String::new();
    for d in 0..depth {
        s.push('\n');
        s.push_str(&" ".repeat(indent + 2 * (d + 1)));
        s.push_str("a:");
    }
    s.push_str(" 1");
    s
}

/// "Billion laughs": nine levels of ten aliases (10⁹ leaves if expanded), in flow style.
fn alias_bomb_flow() -> String {
    let mut parts = vec!["&a [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]".to_string()];
    for (prev, name) in "abcdefgh".chars().zip("bcdefghi".chars()) {
        parts.push(format!(
            "&{name} [{}]",
            vec![format!("*{prev}"); 10].join(", ")
        ));
    }
    format!("[{}]", parts.join(", "))
}

/// The same bomb as top-level keys before the file, and a reference to it.
fn alias_bomb_block(leaf: &str) -> (String, String) {
    let mut head = format!("x0: &a [{}]\n", [leaf; 10].join(", "));
    for (k, (prev, name)) in "abcdefgh".chars().zip("bcdefghi".chars()).enumerate() {
        head.push_str(&format!(
            "x{}: &{name} [{}]\n",
            k + 1,
            vec![format!("*{prev}"); 10].join(", ")
        ));
    }
    (head, "*i".to_string())
}

/// The generator of the fuzz inputs.
pub struct Generator<'a> {
    seeds: &'a [Seed],
    rng: Rng,
}

impl<'a> Generator<'a> {
    /// Inputs from `seeds`, the stream seeded with `seed`.
    pub fn new(seeds: &'a [Seed], seed: u64) -> Self {
        Generator {
            seeds,
            rng: Rng::new(seed),
        }
    }

    /// The `index`-th input.
    pub fn input(&mut self, index: usize) -> Input {
        let seed = &self.seeds[self.rng.below(self.seeds.len())];
        let kind = if self.rng.percent(8) {
            *self
                .rng
                .pick(&[Kind::Sweep, Kind::Case, Kind::Optimization])
        } else {
            seed.kind
        };
        let n = match self.rng.below(100) {
            0..=59 => 1,
            60..=84 => 2,
            _ => 3 + self.rng.below(2),
        };
        let mut text = seed.text.clone();
        let mut labels = Vec::new();
        let mut target = None;
        let mut raw_bytes: Option<Vec<u8>> = None;
        for _ in 0..n {
            let (t, label, tg) = self.mutate(&text);
            text = t;
            labels.push(label);
            target = tg;
        }
        // A few files that are not UTF-8 at all.
        if self.rng.percent(1) {
            let mut b = text.clone().into_bytes();
            let at = self.rng.below(b.len() + 1);
            b.splice(at..at, [0xFF, 0xFE, 0xC3]);
            raw_bytes = Some(b);
            labels.push("bytes:invalid-utf8".to_string());
        }
        if n > 1 || kind != seed.kind || raw_bytes.is_some() {
            target = None;
        }
        Input {
            index,
            seed: seed.name.clone(),
            kind,
            labels,
            bytes: raw_bytes.unwrap_or_else(|| text.into_bytes()),
            target,
        }
    }

    /// One mutation of `text`: the new text, its label and, for a targeted one, the target.
    fn mutate(&mut self, text: &str) -> (String, String, Option<Target>) {
        let sites = sites(text);
        let values: Vec<&Site> = sites.iter().filter(|s| !s.is_key).collect();
        let keys: Vec<&Site> = sites.iter().filter(|s| s.is_key).collect();
        let r = &mut self.rng;
        let choice = r.below(100);
        if (values.is_empty() && choice < 55) || (keys.is_empty() && (55..70).contains(&choice)) {
            return (WHOLE[0].to_string(), "whole:empty".to_string(), None);
        }
        match choice {
            // A value replaced.
            0..=54 => {
                let site = *r.pick(&values);
                let (class, replacement): (&str, String) = match r.below(9) {
                    0 | 1 => ("type", r.pick(TYPE_SWAPS).to_string()),
                    2 => ("non-finite", r.pick(NON_FINITE).to_string()),
                    3 | 4 => ("huge", r.pick(HUGE).to_string()),
                    5 => ("small", r.pick(SMALL).to_string()),
                    6 => ("name", r.pick(NAMES).to_string()),
                    7 => match r.below(4) {
                        0 => ("long", "x".repeat(100_000)),
                        1 => ("long", "9".repeat(5_000)),
                        2 => ("long", format!("0.{}1", "0".repeat(5_000))),
                        _ => ("long", format!("\"{}\"", "é".repeat(50_000))),
                    },
                    _ => {
                        let (a, b) = (r.pick(HUGE), r.pick(SMALL));
                        ("pair", format!("[{a}, {b}]"))
                    }
                };
                let line = site.line + 1;
                let span = replacement.matches('\n').count();
                let new = replace_at(text, site, &replacement);
                (
                    new,
                    format!("value:{class}"),
                    Some(Target {
                        first_line: line,
                        last_line: line + span,
                        key: site.key.clone(),
                        parent: site.parent.clone(),
                    }),
                )
            }
            // A key replaced.
            55..=69 => {
                let site = *r.pick(&keys);
                let (class, replacement): (&str, String) = match r.below(6) {
                    0 | 1 => ("odd", r.pick(ODD_KEYS).to_string()),
                    2 => (
                        "long",
                        "k".repeat(if r.percent(50) { 300 } else { 100_000 }),
                    ),
                    3 => {
                        // A typo: one character dropped.
                        let k = &site.key;
                        let cut = r.below(k.len().max(1));
                        let typo: String = k
                            .char_indices()
                            .filter(|(i, _)| *i != cut)
                            .map(|(_, c)| c)
                            .collect();
                        ("typo", typo)
                    }
                    4 => ("upper", site.key.to_uppercase()),
                    _ => {
                        // Another key of the same parent: a duplicated key.
                        let sib: Vec<&&Site> =
                            keys.iter().filter(|k| k.parent == site.parent).collect();
                        ("duplicate", r.pick(&sib).key.clone())
                    }
                };
                let line = site.line + 1;
                let new = replace_at(text, site, &replacement);
                let shown = if replacement.len() <= 300 && !replacement.is_empty() {
                    replacement.trim_matches(['"', '\'']).to_string()
                } else {
                    site.key.clone()
                };
                let target = Some(Target {
                    first_line: line,
                    last_line: line,
                    key: shown,
                    parent: site.parent.clone(),
                });
                (new, format!("key:{class}"), target)
            }
            // Deep nesting.
            70..=75 => {
                let depth = *r.pick(&[10, 127, 128, 129, 1_000, 10_000, 100_000]);
                if values.is_empty() || r.percent(15) {
                    let indent = 0;
                    let d = depth.min(2_000);
                    return (
                        format!("{text}\nnest:{}\n", nested_block(indent, d)),
                        format!("nest:block-{d}"),
                        None,
                    );
                }
                let site = *r.pick(&values);
                let style = r.below(6);
                let new = replace_at(text, site, &nested(style, depth));
                (new, format!("nest:style{style}-{depth}"), None)
            }
            // Aliases and anchors.
            76..=81 => match r.below(5) {
                0 if !values.is_empty() => {
                    let site = *r.pick(&values);
                    (
                        replace_at(text, site, &alias_bomb_flow()),
                        "alias:bomb-flow".to_string(),
                        None,
                    )
                }
                1 if !values.is_empty() => {
                    let site = *r.pick(&values);
                    let leaf = *r.pick(&["lol", "1", "{torque_nm: 50}", "0.1"]);
                    let (head, refer) = alias_bomb_block(leaf);
                    let body = replace_at(text, site, &refer);
                    (
                        format!("{head}{body}"),
                        "alias:bomb-block".to_string(),
                        None,
                    )
                }
                2 if values.len() >= 2 => {
                    // Anchor one value, alias it at another place (maybe before its anchor).
                    let a = *r.pick(&values);
                    let b = *r.pick(&values);
                    if a.line == b.line {
                        return (
                            replace_at(text, b, "*nope"),
                            "alias:undefined".to_string(),
                            None,
                        );
                    }
                    let first = replace_at(text, b, "*x");
                    let anchored = format!(
                        "&x {}",
                        &text.split('\n').nth(a.line).unwrap()[a.start..a.end]
                    );
                    (
                        replace_at(&first, a, &anchored),
                        "alias:moved".to_string(),
                        None,
                    )
                }
                3 if !values.is_empty() => {
                    let site = *r.pick(&values);
                    let v = *r.pick(&[
                        "&s [*s]",
                        "&m {a: *m}",
                        "*nope",
                        "{<<: *nope}",
                        "&z {<<: [*z]}",
                    ]);
                    (replace_at(text, site, v), "alias:self".to_string(), None)
                }
                _ => {
                    // A merge key in a flow mapping.
                    let m = "x-defaults: &d {torque_nm: 50, speed_rpm: 1500}\n";
                    let body = text.replacen("{", "{<<: *d, ", 1);
                    (format!("{m}{body}"), "alias:merge".to_string(), None)
                }
            },
            // Duplicated, deleted, moved lines.
            82..=85 => {
                let lines: Vec<&str> = text.split('\n').collect();
                let i = r.below(lines.len());
                let mut out: Vec<&str> = lines.clone();
                let label = match r.below(3) {
                    0 => {
                        out.insert(i, lines[i]);
                        "lines:duplicate"
                    }
                    1 => {
                        out.remove(i);
                        "lines:delete"
                    }
                    _ => {
                        let j = r.below(lines.len());
                        out.swap(i, j);
                        "lines:swap"
                    }
                };
                (out.join("\n"), label.to_string(), None)
            }
            // Broken syntax.
            86..=93 => {
                let label;
                let new = match r.below(8) {
                    0 => {
                        label = "syntax:truncate";
                        let mut at = r.below(text.len() + 1);
                        while !text.is_char_boundary(at) {
                            at -= 1;
                        }
                        text[..at].to_string()
                    }
                    1 => {
                        label = "syntax:unclosed";
                        match text.rfind(['}', ']']) {
                            Some(i) => format!("{}{}", &text[..i], &text[i + 1..]),
                            None => format!("{text}\nextra: [1, 2\n"),
                        }
                    }
                    2 => {
                        label = "syntax:stray-bracket";
                        let mut at = r.below(text.len() + 1);
                        while !text.is_char_boundary(at) {
                            at -= 1;
                        }
                        let c = *r.pick(&[
                            "{", "[", "}", "]", ",", ":", "\"", "'", "&", "*", "!", "|", ">", "%",
                            "@", "`",
                        ]);
                        format!("{}{c}{}", &text[..at], &text[at..])
                    }
                    3 => {
                        label = "syntax:tabs";
                        if r.percent(50) {
                            text.replace("  ", "\t")
                        } else {
                            text.replacen(": ", ":\t", 1 + r.below(4))
                        }
                    }
                    4 => {
                        label = "syntax:bom";
                        if r.percent(60) {
                            format!("\u{feff}{text}")
                        } else {
                            text.replacen('\n', "\n\u{feff}", 1 + r.below(3))
                        }
                    }
                    5 => {
                        label = "syntax:line-endings";
                        match r.below(3) {
                            0 => text.replace('\n', "\r\n"),
                            1 => text.replace('\n', "\r"),
                            _ => text.replacen('\n', "\u{2028}", 2),
                        }
                    }
                    6 => {
                        label = "syntax:control";
                        let mut at = r.below(text.len() + 1);
                        while !text.is_char_boundary(at) {
                            at -= 1;
                        }
                        let c = *r.pick(&["\0", "\u{7}", "\u{1b}[31m", "\u{fffe}", "\u{85}"]);
                        format!("{}{c}{}", &text[..at], &text[at..])
                    }
                    _ => {
                        label = "syntax:indent";
                        let lines: Vec<String> = text
                            .split('\n')
                            .map(|l| {
                                if !l.is_empty() && r.percent(30) {
                                    format!(" {l}")
                                } else {
                                    l.to_string()
                                }
                            })
                            .collect();
                        lines.join("\n")
                    }
                };
                (new, label.to_string(), None)
            }
            // Documents, directives, tags.
            94..=96 => {
                let (new, label) = match r.below(5) {
                    0 => (format!("{text}\n---\nname: second\n"), "doc:two"),
                    1 => (format!("%YAML 1.1\n---\n{text}"), "doc:directive"),
                    2 => (format!("%YAML 9.9\n---\n{text}"), "doc:bad-directive"),
                    3 => (format!("--- !custom\n{text}"), "doc:tag"),
                    _ => (
                        format!("{text}\n...\ntrailing: garbage\n"),
                        "doc:end-marker",
                    ),
                };
                (new, label.to_string(), None)
            }
            // The whole file replaced.
            _ => (
                r.pick(WHOLE).to_string(),
                "whole:replaced".to_string(),
                None,
            ),
        }
    }
}

/// `text` with the site's bytes replaced by `with`.
pub fn replace_at(text: &str, site: &Site, with: &str) -> String {
    let mut out = String::with_capacity(text.len() + with.len());
    for (i, line) in text.split('\n').enumerate() {
        if i > 0 {
            out.push('\n');
        }
        if i == site.line {
            out.push_str(&line[..site.start]);
            out.push_str(with);
            out.push_str(&line[site.end..]);
        } else {
            out.push_str(line);
        }
    }
    out
}

/// Whether a text holds no YAML document: only a BOM, blanks, comments and markers.
pub fn is_blank(text: &str) -> bool {
    text.trim_start_matches('\u{feff}')
        .lines()
        .map(str::trim)
        .all(|l| l.is_empty() || l.starts_with('#') || l == "---" || l == "...")
}
