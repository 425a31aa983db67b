//! Names in study files, for every reader of them: the closest known name to a misspelt one,
//! and the line and column where a key is written.

/// The candidate closest to `name`, if one is close enough to be a likely typo: the highest
/// Jaro–Winkler similarity above 0.7 (which favours a shared beginning, so a name written
/// without its unit finds the full one).
pub(crate) fn closest<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(name, c), c))
        .filter(|(s, _)| *s > 0.7)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

/// Adds "at line L column C" to a deserialization message that has no location, finding the
/// first key it names (the first `name` in backticks) in the text.
pub(crate) fn with_location(text: &str, message: &str) -> String {
    if message.contains(" line ") {
        return message.to_string();
    }
    let key = message.split('`').nth(1);
    match key.and_then(|k| locate_key(text, k)) {
        Some((line, col)) => format!("{message} (at line {line} column {col})"),
        None => message.to_string(),
    }
}

/// Line and column (1-based) of the first place `key` is written as a mapping key. An empty
/// key is found where it is written quoted (`"": 1` or `'': 1`). Each search step moves past
/// the text it looked at, so locating always ends.
pub(crate) fn locate_key(text: &str, key: &str) -> Option<(usize, usize)> {
    if key.is_empty() {
        return ["\"\"", "''"]
            .into_iter()
            .filter_map(|quoted| locate_quoted_empty(text, quoted))
            .min();
    }
    for (i, line) in text.lines().enumerate() {
        let mut from = 0;
        while let Some(pos) = line[from..].find(key) {
            let start = from + pos;
            let before = line[..start].chars().next_back();
            let after = line[start + key.len()..].trim_start();
            let starts_token = before.is_none_or(|c| c.is_whitespace() || "{,-'\"".contains(c));
            let after = after
                .strip_prefix(['"', '\''])
                .unwrap_or(after)
                .trim_start();
            if starts_token && after.starts_with(':') {
                return Some((i + 1, start + 1));
            }
            // `key` is not empty: the search moves forward
            from = start + key.len();
        }
    }
    None
}

/// Line and column of an empty key written as `quoted` (`""` or `''`) followed by `:`.
fn locate_quoted_empty(text: &str, quoted: &str) -> Option<(usize, usize)> {
    for (i, line) in text.lines().enumerate() {
        let mut from = 0;
        while let Some(pos) = line[from..].find(quoted) {
            let start = from + pos;
            let before = line[..start].chars().next_back();
            let starts_token = before.is_none_or(|c| c.is_whitespace() || "{,-".contains(c));
            if starts_token && line[start + quoted.len()..].trim_start().starts_with(':') {
                return Some((i + 1, start + 1));
            }
            from = start + quoted.len();
        }
    }
    None
}

/// Longest run or sweep name, in characters.
pub(crate) const MAX_NAME_CHARS: usize = 100;

/// Checks that `name` (the `name` key of a study file) is one plain folder name, the run's
/// folder under `results/`: 1 to [`MAX_NAME_CHARS`] letters, digits, `-`, `_` or `.`, not
/// starting with `.` (so never `.`, `..`, a hidden folder, a path with `/` or `\`, or NUL).
pub(crate) fn check_folder_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.chars().count() <= MAX_NAME_CHARS
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || "-_.".contains(c));
    if ok {
        return Ok(());
    }
    let shown: String = name.chars().take(MAX_NAME_CHARS).collect();
    Err(format!(
        "name: `{}` is not a folder name (allowed: 1 to {MAX_NAME_CHARS} letters, digits, `-`, `_`, `.`; not starting with `.`)",
        shown.escape_debug()
    ))
}

/// Line and column of `key` written as a mapping key at or after the top-level `section` key.
pub(crate) fn locate_in(text: &str, section: &str, key: &str) -> Option<(usize, usize)> {
    let (line, _) = locate_key(text, section)?;
    let rest: Vec<&str> = text.lines().skip(line - 1).collect();
    let (l, c) = locate_key(&rest.join("\n"), key)?;
    Some((line + l - 1, c))
}

/// `message` with " (at line L column C)" appended when the location is known.
pub(crate) fn at(message: String, location: Option<(usize, usize)>) -> String {
    match location {
        Some((line, column)) => format!("{message} (at line {line} column {column})"),
        None => message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_finds_a_typo_and_a_name_without_its_unit_but_not_a_stranger() {
        assert_eq!(
            closest("populaton", ["population", "seed"]),
            Some("population")
        );
        assert_eq!(
            closest(
                "flywheel_inertia",
                ["support_span_mm", "flywheel_inertia_kgm2"]
            ),
            Some("flywheel_inertia_kgm2")
        );
        assert_eq!(closest("zzz", ["population", "seed"]), None);
        assert_eq!(closest("anything", []), None);
    }

    #[test]
    fn a_key_is_located_inside_its_section() {
        let text = "name: x\nbase:\n  torque_nm: 50\nsimulation:\n  dt_s: 1.0e-5\n  torque_nm: 9\n";
        assert_eq!(locate_key(text, "torque_nm"), Some((3, 3)));
        assert_eq!(locate_in(text, "simulation", "torque_nm"), Some((6, 3)));
        assert_eq!(locate_in(text, "nowhere", "torque_nm"), None);
        assert_eq!(
            at("bad".to_string(), Some((6, 3))),
            "bad (at line 6 column 3)"
        );
        assert_eq!(
            with_location(text, "unknown field `dt_s`"),
            "unknown field `dt_s` (at line 5 column 3)"
        );
    }

    #[test]
    fn an_empty_key_is_located_without_looping() {
        // Regression: `find("")` matched at every place without advancing.
        let text = "name: x\nbase: {\"\": 50}\n";
        assert_eq!(locate_key(text, ""), Some((2, 8)));
        assert_eq!(locate_key("torque_nm: 1\n''  : 2\n", ""), Some((2, 1)));
        assert_eq!(locate_key("torque_nm: 1\n", ""), None);
        assert_eq!(
            with_location(text, "unknown parameter ``"),
            "unknown parameter `` (at line 2 column 8)"
        );
        assert_eq!(locate_in(text, "base", ""), Some((2, 8)));
    }

    #[test]
    fn a_name_is_one_plain_folder_name() {
        for good in ["small", "paper-ga", "run_2.v1", "名前"] {
            assert!(check_folder_name(good).is_ok(), "{good}");
        }
        let long = "x".repeat(MAX_NAME_CHARS + 1);
        for bad in [
            "", "/", "../../x", "..", ".", ".hidden", "a/b", "a\\b", "a\0b", "a b", &long,
        ] {
            let e = check_folder_name(bad).unwrap_err();
            assert!(
                e.contains("name:") && e.contains("allowed: 1 to 100"),
                "{bad}: {e}"
            );
        }
    }
}
