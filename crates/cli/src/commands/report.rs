//! `sweep report`: one self-contained HTML page of a result folder, `DIR/report.html`.

use std::io::Write;
use std::path::Path;

/// `sweep report`: writes the page and prints its path. A sweep dataset that lacks parts of
/// its design is reported from the parts there are, with a warning saying what is missing
/// (and the page says it too).
pub fn report(dir: &Path, measure: Option<&str>) -> anyhow::Result<()> {
    super::plot::warn_if_incomplete(dir, "the report shows")?;
    let out = drivesweep_figures::report::report(dir, measure)?;
    writeln!(std::io::stdout().lock(), "wrote {}", out.display())?;
    Ok(())
}
