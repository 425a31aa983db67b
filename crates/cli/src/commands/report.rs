//! `sweep report`: one self-contained HTML page of a result folder, `DIR/report.html`.

use std::io::Write;
use std::path::Path;

/// `sweep report`: writes the page and prints its path.
pub fn report(dir: &Path, measure: Option<&str>) -> anyhow::Result<()> {
    let out = drivesweep_figures::report::report(dir, measure)?;
    writeln!(std::io::stdout().lock(), "wrote {}", out.display())?;
    Ok(())
}
