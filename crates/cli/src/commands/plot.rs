//! `sweep plot`: the figures of a result folder, in `DIR/figures/`.

use std::path::Path;

/// `sweep plot`: draws every figure of `dir` and prints the files written.
pub fn plot(dir: &Path, measure: Option<&str>) -> anyhow::Result<()> {
    for f in drivesweep_figures::plot::plot(dir, measure)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}
