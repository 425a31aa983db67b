//! `sweep explore`: the interactive page of a sweep dataset, `DIR/explore.html`.

use std::io::Write;
use std::path::Path;

/// `sweep explore`: writes the page and prints its path and how many rows it holds.
pub fn explore(dir: &Path, measure: Option<&str>, max_rows: usize) -> anyhow::Result<()> {
    super::plot::warn_if_incomplete(dir, "the page shows")?;
    let e = drivesweep_explore::explore_rows(dir, measure, max_rows)?;
    let mut out = std::io::stdout().lock();
    if e.embedded < e.rows {
        writeln!(
            out,
            "wrote {} ({} of {} rows, evenly spaced, and the best designs)",
            e.path.display(),
            e.embedded,
            e.rows
        )?;
    } else {
        writeln!(out, "wrote {} ({} rows)", e.path.display(), e.rows)?;
    }
    Ok(())
}
