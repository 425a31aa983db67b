//! `sweep plot`: the figures of a result folder, in `DIR/figures/`.

use std::io::Write;
use std::path::Path;

/// `sweep plot`: draws every figure of `dir`, then prints the files written.
pub fn plot(dir: &Path, measure: Option<&str>) -> anyhow::Result<()> {
    let files = drivesweep_figures::plot::plot(dir, measure)?;
    let mut out = std::io::stdout().lock();
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}
