//! Study files, read once for every command: case files and `--set` overrides
//! ([`case`]), sweep files ([`sweep_file`]); optimisation files are read by
//! [`crate::optimize`] on the same helpers. Every reader reports the field's path, its line and
//! column, and the closest known name, all through [`names`].
//!
//! Every reader reads through [`read_text`] and [`check_text`] before the YAML parser sees the
//! text: a study file is at most [`MAX_FILE_BYTES`] long and nests at most [`MAX_NESTING`]
//! levels, so parsing time and memory are bounded whatever the file holds. When parsing fails,
//! [`unclosed_flow`] names an unclosed or mismatched bracket, and [`kind_hint`] says which
//! command a file of another kind is for.

use std::io::Read;
use std::path::Path;

pub mod case;
pub(crate) mod names;
pub(crate) mod numbers;
pub(crate) mod optimization_file;
pub(crate) mod output;
pub(crate) mod simulation;
pub(crate) mod sweep_file;
pub(crate) mod variable;

/// Parses a study file's text as `T`, after [`check_text`]: when the parser fails, an unclosed
/// or mismatched bracket is named ([`unclosed_flow`]), else `explain` turns the parser's
/// message into the reader's (its location, the closest known key), and the kind of file the
/// text looks like is hinted when it is not `kind` ([`kind_hint`]). The one parsing path of
/// case, sweep and optimisation files.
pub(crate) fn parse_yaml<T: serde::de::DeserializeOwned>(
    text: &str,
    kind: FileKind,
    explain: impl Fn(&str) -> String,
) -> Result<T, String> {
    check_text(text)?;
    serde_norway::from_str(text).map_err(|e| {
        let message = unclosed_flow(text).unwrap_or_else(|| explain(&e.to_string()));
        match kind_hint(text, kind) {
            Some(hint) => format!("{message}; {hint}"),
            None => message,
        }
    })
}

/// Largest study file read \[bytes\] (16 MiB; the largest example is a few kB).
pub(crate) const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Deepest nesting of a study file: flow `[`/`{` and block indentation levels together (the
/// deepest study file needs six).
pub(crate) const MAX_NESTING: usize = 64;

/// Reads a study file as UTF-8 text, refusing one larger than [`MAX_FILE_BYTES`] without
/// reading more than that.
pub(crate) fn read_text(path: &Path) -> std::io::Result<String> {
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            too_large_message(),
        ));
    }
    String::from_utf8(bytes).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )
    })
}

fn too_large_message() -> String {
    format!(
        "the file is larger than the {} MiB a study file may have",
        MAX_FILE_BYTES / (1024 * 1024)
    )
}

/// Checks a study file's text before it is parsed: at most [`MAX_FILE_BYTES`] long and at most
/// [`MAX_NESTING`] levels deep (the message names the line and column where the limit is
/// passed).
pub(crate) fn check_text(text: &str) -> Result<(), String> {
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(too_large_message());
    }
    match scan(text).too_deep {
        Some((line, column)) => Err(format!(
            "the file nests deeper than {MAX_NESTING} levels at line {line} column {column} \
             (allowed: at most {MAX_NESTING} nested `[`, `{{` and indentation levels)"
        )),
        None => Ok(()),
    }
}

/// An unclosed or mismatched flow bracket, as a message with its line and column (`None` when
/// the brackets pair up). Used when the parser fails, whose own message may be a type error far
/// from the missing bracket.
pub(crate) fn unclosed_flow(text: &str) -> Option<String> {
    let s = scan(text);
    if let Some((c, line, column, (oc, ol, ocol))) = s.mismatch {
        return Some(format!(
            "`{c}` at line {line} column {column} does not close the `{oc}` opened at line {ol} \
             column {ocol} (expected `{}`)",
            closer(oc)
        ));
    }
    s.unclosed.map(|(c, line, column)| {
        format!(
            "the `{c}` opened at line {line} column {column} is never closed (a `{}` is \
             missing: a flow {} must be closed)",
            closer(c),
            if c == '{' { "mapping" } else { "sequence" }
        )
    })
}

fn closer(open: char) -> char {
    if open == '{' {
        '}'
    } else {
        ']'
    }
}

/// A bracket and where it is written: (the character, line, column).
type Bracket = (char, usize, usize);

/// What the flow/indentation scan found.
#[derive(Debug, Default)]
struct Scan {
    /// Where the nesting first passes [`MAX_NESTING`].
    too_deep: Option<(usize, usize)>,
    /// The innermost bracket still open at the end.
    unclosed: Option<Bracket>,
    /// The first closing bracket that closes nothing or the wrong kind, and the open one.
    mismatch: Option<(char, usize, usize, Bracket)>,
}

/// One pass over the text: flow brackets (outside quotes and comments, and in block context
/// only where a value starts) and block indentation levels (including compact `- - x`
/// entries). Every step moves forward, so it ends in time linear in the text.
fn scan(text: &str) -> Scan {
    let mut out = Scan::default();
    let mut open: Vec<(char, usize, usize)> = Vec::new();
    let mut indents: Vec<usize> = Vec::new();
    let mut quote: Option<char> = None;
    let mut block_scalar: Option<usize> = None;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let indent = line.len() - line.trim_start_matches(' ').len();
        let content = line.trim_start();
        if let Some(bi) = block_scalar {
            if content.is_empty() || indent > bi {
                continue;
            }
            block_scalar = None;
        }
        if open.is_empty() && quote.is_none() && !content.is_empty() && !content.starts_with('#') {
            // Block context: this line's indentation and compact sequence entries.
            let mut positions = vec![indent];
            let bytes = line.as_bytes();
            let mut k = indent;
            while k < bytes.len()
                && bytes[k] == b'-'
                && bytes.get(k + 1).is_some_and(|b| *b == b' ')
            {
                k += 1;
                while k < bytes.len() && bytes[k] == b' ' {
                    k += 1;
                }
                positions.push(k);
            }
            for p in positions {
                while indents.last().is_some_and(|&t| t > p) {
                    indents.pop();
                }
                if indents.last() != Some(&p) {
                    indents.push(p);
                }
            }
            if indents.len() > MAX_NESTING && out.too_deep.is_none() {
                out.too_deep = Some((line_no, indent + 1));
            }
        }
        // Characters: quotes, comments, brackets.
        let mut prev_sig: Option<char> = None; // previous non-space character of this line
        let mut prev_space = true;
        let mut chars = line.char_indices().peekable();
        // the column of byte `b`, counted on from the last one asked for (linear in the line)
        let (mut counted_to, mut counted) = (0usize, 0usize);
        while let Some((b, c)) = chars.next() {
            counted += line[counted_to..b].chars().count();
            counted_to = b;
            let column = counted + 1;
            if let Some(q) = quote {
                if q == '"' && c == '\\' {
                    chars.next();
                } else if c == q {
                    if q == '\'' && chars.peek().is_some_and(|(_, n)| *n == '\'') {
                        chars.next();
                    } else {
                        quote = None;
                    }
                }
                prev_sig = Some(c);
                prev_space = false;
                continue;
            }
            if c == ' ' || c == '\t' {
                prev_space = true;
                continue;
            }
            if c == '#' && prev_space {
                break;
            }
            let value_start = if open.is_empty() {
                prev_sig.is_none() || (prev_space && matches!(prev_sig, Some(':' | '-' | '?')))
            } else {
                prev_sig.is_none() || matches!(prev_sig, Some('[' | '{' | ',' | ':' | '-' | '?'))
            };
            if value_start && (c == '"' || c == '\'') {
                quote = Some(c);
            } else if value_start && (c == '&' || c == '!') {
                // an anchor or a tag: the value starts after it
                while chars.peek().is_some_and(|(_, n)| *n != ' ' && *n != '\t') {
                    chars.next();
                }
                continue;
            } else if open.is_empty() && value_start && (c == '|' || c == '>') {
                block_scalar = Some(indent);
                break;
            } else if (c == '[' || c == '{') && (value_start || !open.is_empty()) {
                open.push((c, line_no, column));
                if indents.len() + open.len() > MAX_NESTING && out.too_deep.is_none() {
                    out.too_deep = Some((line_no, column));
                }
            } else if (c == ']' || c == '}') && !open.is_empty() {
                let (oc, ol, ocol) = *open.last().expect("not empty");
                if closer(oc) == c {
                    open.pop();
                } else if out.mismatch.is_none() {
                    out.mismatch = Some((c, line_no, column, (oc, ol, ocol)));
                }
            }
            prev_sig = Some(c);
            prev_space = false;
        }
        if out.too_deep.is_some() {
            // enough is known; the rest need not be read
            return out;
        }
    }
    out.unclosed = open.last().copied();
    out
}

/// The kinds of study file, for [`kind_hint`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FileKind {
    /// A sweep file (`sweep plan`, `sweep run`).
    Sweep,
    /// An optimisation file (`sweep optimize`).
    Optimization,
    /// A case file (`sweep simulate`).
    Case,
}

/// Top-level keys only a sweep file has.
const SWEEP_ONLY_KEYS: [&str; 3] = ["design", "output", "limits"];

/// Top-level keys only an optimisation file has.
const OPTIMIZATION_ONLY_KEYS: [&str; 13] = [
    "algorithm",
    "population",
    "generations",
    "stall_generations",
    "stall_tolerance",
    "convergence_tolerance",
    "variables",
    "objectives",
    "combine",
    "operating_point",
    "operating_points",
    "operators",
    "source",
];

/// The top-level keys of a block mapping, with their line and column (unquoted or quoted).
fn top_level_keys(text: &str) -> Vec<(String, usize)> {
    let mut keys = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.starts_with([' ', '\t', '#', '-', '{', '[']) || line.starts_with("---") {
            continue;
        }
        let Some(colon) = line.find(':') else {
            continue;
        };
        let key = line[..colon].trim().trim_matches(['"', '\'']);
        if !key.is_empty() {
            keys.push((key.to_string(), i + 1));
        }
    }
    keys
}

/// When a file read as `expected` looks like another kind of study file, says so and which
/// command reads it: "this looks like an optimisation file (`algorithm` at line 2): use `sweep
/// optimize FILE`". `None` when it does not.
pub(crate) fn kind_hint(text: &str, expected: FileKind) -> Option<String> {
    let keys = top_level_keys(text);
    if keys.is_empty() {
        return None;
    }
    let first = |list: &[&str]| {
        keys.iter()
            .find(|(k, _)| list.contains(&k.as_str()))
            .map(|(k, l)| format!("`{k}` at line {l}"))
    };
    let sweep = first(&SWEEP_ONLY_KEYS);
    let optimization = first(&OPTIMIZATION_ONLY_KEYS);
    let case = keys
        .iter()
        .all(|(k, _)| drivesweep_model::params::spec(k).is_some());
    let (kind, command, why) = match expected {
        FileKind::Sweep | FileKind::Case if sweep.is_none() && optimization.is_some() => {
            ("an optimisation file", "sweep optimize FILE", optimization?)
        }
        FileKind::Optimization | FileKind::Case if sweep.is_some() => (
            "a sweep file",
            "sweep plan FILE` or `sweep run FILE",
            sweep?,
        ),
        FileKind::Sweep | FileKind::Optimization if case => (
            "a case file",
            "sweep simulate FILE",
            format!(
                "only parameter names, `{}` at line {}",
                keys[0].0, keys[0].1
            ),
        ),
        FileKind::Case if keys.iter().any(|(k, _)| k == "name") => (
            "a study file, not a case file",
            "sweep run FILE` or `sweep optimize FILE",
            {
                let (k, l) = keys.iter().find(|(k, _)| k == "name")?;
                format!("`{k}` at line {l}")
            },
        ),
        _ => return None,
    };
    Some(format!("this looks like {kind} ({why}): use `{command}`"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_nesting_is_refused_before_parsing_with_its_line() {
        // Regression: 100,000 nested `[` took 36 s to parse.
        let text = format!("name: x\nextra: {}\n", "[".repeat(100_000));
        let start = std::time::Instant::now();
        let e = check_text(&text).unwrap_err();
        assert!(start.elapsed().as_secs_f64() < 1.0);
        assert!(e.contains("deeper than 64") && e.contains("line 2"), "{e}");
        // Block indentation counts too.
        let mut deep = String::new();
        for k in 0..70 {
            deep.push_str(&format!("{}k{k}:\n", " ".repeat(k)));
        }
        assert!(check_text(&deep).unwrap_err().contains("line 65"));
        assert!(check_text("- - - x\n").is_ok());
        // Brackets inside quotes, comments and plain scalars are not nesting.
        let text = format!(
            "name: \"{0}\"\n# {0}\nnote: a{0}\nq: '{0}'\n",
            "[".repeat(200)
        );
        assert!(check_text(&text).is_ok());
        assert!(unclosed_flow(&text).is_none());
    }

    #[test]
    fn the_example_files_pass_the_text_checks() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../sweeps");
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "yaml") {
                let text = read_text(&path).unwrap();
                assert!(check_text(&text).is_ok(), "{}", path.display());
                assert!(unclosed_flow(&text).is_none(), "{}", path.display());
            }
        }
    }

    #[test]
    fn an_unclosed_bracket_is_named_with_its_line() {
        let e = unclosed_flow("name: x\nlimits: {max_points: 1000\n").unwrap();
        assert!(
            e.contains("`{` opened at line 2 column 9") && e.contains("`}`"),
            "{e}"
        );
        let e = unclosed_flow("a: {b: [1, 2}\n").unwrap();
        assert!(
            e.contains("`}` at line 1 column 13") && e.contains("`[`"),
            "{e}"
        );
        assert!(unclosed_flow("a: {b: [1, 2], c: 'x]'}\n").is_none());
    }

    #[test]
    fn a_file_of_another_kind_is_named_with_its_command() {
        let ga = "name: g\nalgorithm: paper\npopulation: 4\n";
        let e = kind_hint(ga, FileKind::Sweep).unwrap();
        assert!(
            e.contains("optimisation file") && e.contains("sweep optimize FILE"),
            "{e}"
        );
        assert!(e.contains("`algorithm` at line 2"), "{e}");
        let case = "torque_nm: 50\nspeed_rpm: 1500\n";
        let e = kind_hint(case, FileKind::Sweep).unwrap();
        assert!(
            e.contains("case file") && e.contains("sweep simulate FILE"),
            "{e}"
        );
        let sweep = "name: s\ndesign:\n  sobol: {}\n";
        let e = kind_hint(sweep, FileKind::Optimization).unwrap();
        assert!(
            e.contains("sweep file") && e.contains("sweep run FILE"),
            "{e}"
        );
        assert!(kind_hint(sweep, FileKind::Case)
            .unwrap()
            .contains("sweep file"));
        assert!(kind_hint(ga, FileKind::Case)
            .unwrap()
            .contains("sweep optimize"));
        assert_eq!(kind_hint(sweep, FileKind::Sweep), None);
        assert_eq!(kind_hint(ga, FileKind::Optimization), None);
        assert_eq!(kind_hint(case, FileKind::Case), None);
    }

    #[test]
    fn a_file_larger_than_the_cap_is_refused_unread() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.yaml");
        let f = std::fs::File::create(&path).unwrap();
        f.set_len(MAX_FILE_BYTES + 1).unwrap();
        let e = read_text(&path).unwrap_err().to_string();
        assert!(e.contains("16 MiB"), "{e}");
    }
}
