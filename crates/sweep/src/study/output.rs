//! The output folder of a study, one set of rules for sweeps and optimisations: where its
//! files may go ([`check_output_dir`]: anywhere but the filesystem root, an empty path or
//! something that is not a folder) and when an earlier run's files may be replaced
//! ([`check_replaceable`]: a folder with files in it only when asked to; a sweep asks with
//! `--resume` or `--overwrite`, which its run checks against the dataset it finds).

use std::path::{Component, Path};

use anyhow::Context;

/// An output folder may be anywhere, but not the filesystem root, not an empty path, and not
/// an existing file or anything else that is not a folder.
pub(crate) fn check_output_dir(dir: &Path) -> Result<(), String> {
    let allowed = "allowed: a folder path other than the filesystem root";
    if dir.as_os_str().is_empty() {
        return Err(format!("the output folder is empty ({allowed})"));
    }
    let lexically_root = dir.has_root()
        && dir.components().all(|c| {
            matches!(
                c,
                Component::RootDir | Component::Prefix(_) | Component::CurDir
            )
        });
    let resolves_to_root = std::fs::canonicalize(dir).is_ok_and(|c| c.parent().is_none());
    if lexically_root || resolves_to_root {
        return Err(format!(
            "the filesystem root cannot be an output folder ({allowed})"
        ));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(format!("exists and is not a folder ({allowed})"));
    }
    Ok(())
}

/// Refuses a folder that already holds files unless `force` (an optimisation's `--force`
/// replaces the files of an earlier run), and a path that is not a folder.
pub(crate) fn check_replaceable(out: &Path, force: bool) -> anyhow::Result<()> {
    if !out.exists() {
        return Ok(());
    }
    anyhow::ensure!(
        out.is_dir(),
        "output path {} exists and is not a directory",
        out.display()
    );
    let non_empty = std::fs::read_dir(out)
        .with_context(|| format!("cannot read output directory {}", out.display()))?
        .next()
        .is_some();
    anyhow::ensure!(
        !non_empty || force,
        "output directory {} is not empty: choose another with --out DIR, or pass --force to replace the files of an earlier run",
        out.display()
    );
    Ok(())
}
