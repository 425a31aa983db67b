//! Names in study files, for every reader of them: the closest known name to a misspelt one,
//! and the line and column where a key is written.

/// The candidate closest to `name`, if one is close enough to be a likely typo: the highest
/// Jaro–Winkler similarity above 0.7 (which favours a shared beginning, so a name written
/// without its unit finds the full one).
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(name, c), c))
        .filter(|(s, _)| *s > 0.7)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

/// Adds "at line L column C" to a deserialization message that has no location, finding the
/// first key it names (the first `name` in backticks) in the text.
pub fn with_location(text: &str, message: &str) -> String {
    if message.contains(" line ") {
        return message.to_string();
    }
    let key = message.split('`').nth(1);
    match key.and_then(|k| locate_key(text, k)) {
        Some((line, col)) => format!("{message} (at line {line} column {col})"),
        None => message.to_string(),
    }
}

/// Line and column (1-based) of the first place `key` is written as a mapping key.
pub fn locate_key(text: &str, key: &str) -> Option<(usize, usize)> {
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
            from = start + key.len();
        }
    }
    None
}

/// Line and column of `key` written as a mapping key at or after the top-level `section` key.
pub fn locate_in(text: &str, section: &str, key: &str) -> Option<(usize, usize)> {
    let (line, _) = locate_key(text, section)?;
    let rest: Vec<&str> = text.lines().skip(line - 1).collect();
    let (l, c) = locate_key(&rest.join("\n"), key)?;
    Some((line + l - 1, c))
}

/// `message` with " (at line L column C)" appended when the location is known.
pub fn at(message: String, location: Option<(usize, usize)>) -> String {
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
}
