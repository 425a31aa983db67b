//! `sweep plot`: the figures of a result folder, in `DIR/figures/`.

use std::io::Write;
use std::path::Path;

use drivesweep_sweep::{completeness, detect, ResultKind};

/// `sweep plot`: draws every figure of `dir`, then prints the files written. A sweep dataset
/// that lacks parts of its design is drawn from the parts there are, with a warning saying
/// what is missing ([`warn_if_incomplete`]).
pub fn plot(dir: &Path, measure: Option<&str>) -> anyhow::Result<()> {
    warn_if_incomplete(dir, "the figures show")?;
    let files = drivesweep_figures::plot::plot(dir, measure)?;
    let mut out = std::io::stdout().lock();
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}

/// Warns on stderr when `dir` is a sweep dataset without every part of its design (a part
/// removed, or a sharded run before its last shard): `warning: DIR: incomplete: 1 of 2 parts
/// missing (points 64..100), 64 of 100 points; <what> only the points there are`. Nothing
/// for a complete dataset or another kind of folder (whose errors the command reports).
pub(crate) fn warn_if_incomplete(dir: &Path, what: &str) -> anyhow::Result<()> {
    if !matches!(detect(dir), Ok(ResultKind::Sweep)) {
        return Ok(());
    }
    if let Some(c) = completeness(dir)? {
        if !c.is_complete() {
            eprintln!(
                "warning: {}: {}; {what} only the points there are",
                dir.display(),
                c.describe()
            );
        }
    }
    Ok(())
}
