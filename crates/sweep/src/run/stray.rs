//! Files in a dataset's `points/` folder that no run of its sweep wrote: another plan's parts
//! (`part-00011-of-00012.parquet` in a sweep of 10 parts), copies (`part-00004-of-00010
//! (copy).parquet`), any other file or folder. Every Parquet reader takes each file there for
//! rows of the dataset, so a run never leaves one in place: it moves it aside, into
//! `DIR/.drivesweep/stray/`, and names it in a warning.
//!
//! Moved aside rather than refused: the run (a Slurm task, say) goes on with a folder that
//! holds only its dataset, nothing the user put there is lost, and the warning says where it
//! went. Moved rather than removed: a file there may be the only copy of something.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::dataset::layout::{points_dir, stray_dir};
use crate::progress::Progress;

/// Warnings naming one file moved aside each (the rest counted in one more).
const NAMED: usize = 20;

/// A path in `folder` for a file named `name` that nothing holds yet: `name`, else `name.1`,
/// `name.2`, …
fn free_path(folder: &Path, name: &OsString) -> PathBuf {
    let plain = folder.join(name);
    if std::fs::symlink_metadata(&plain).is_err() {
        return plain;
    }
    (1u64..)
        .map(|n| {
            let mut s = name.clone();
            s.push(format!(".{n}"));
            folder.join(s)
        })
        .find(|p| std::fs::symlink_metadata(p).is_err())
        .expect("a free name")
}

/// Moves `entries` (of `dir/points`) into `dir/.drivesweep/stray/` under their own names (a
/// name taken there gets `.1`, `.2`, … appended) and warns, naming each one and where it went;
/// `why` says what they are not (`not parts of this sweep (…)`). An entry already gone is
/// skipped (another shard of the same sweep moved it).
pub(super) fn move_aside(
    dir: &Path,
    entries: &[PathBuf],
    why: &str,
    progress: &mut dyn Progress,
) -> anyhow::Result<()> {
    if entries.is_empty() {
        return Ok(());
    }
    let stray = stray_dir(dir);
    std::fs::create_dir_all(&stray)
        .with_context(|| format!("cannot create {}", stray.display()))?;
    let mut moved: Vec<(&Path, PathBuf)> = Vec::new();
    for e in entries {
        let name = e.file_name().map(OsString::from).unwrap_or_default();
        let target = free_path(&stray, &name);
        match std::fs::rename(e, &target) {
            Ok(()) => moved.push((e, target)),
            Err(err) if err.kind() == std::io::ErrorKind::NotFound => {}
            Err(err) => {
                return Err(anyhow::anyhow!(
                    "{} is {why}, and cannot be moved aside to {}: {err}; move it out of {}",
                    e.display(),
                    target.display(),
                    points_dir(dir).display()
                ))
            }
        }
    }
    for (from, to) in moved.iter().take(NAMED) {
        progress.warning(&format!(
            "{} is {why}: moved to {}, so that no reader of {} takes it for rows of the dataset",
            from.display(),
            to.display(),
            points_dir(dir).display()
        ));
    }
    if moved.len() > NAMED {
        progress.warning(&format!(
            "{} more files of {} that are {why} moved to {}",
            moved.len() - NAMED,
            points_dir(dir).display(),
            stray.display()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::layout::{foreign_entries, PartLayout};

    #[derive(Default)]
    struct Warnings(Vec<String>);

    impl Progress for Warnings {
        fn warning(&mut self, text: &str) {
            self.0.push(text.to_string());
        }
    }

    #[test]
    fn only_the_parts_of_the_layout_stay_and_each_other_file_is_named_and_kept_aside() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let points = points_dir(dir);
        std::fs::create_dir_all(points.join("older")).unwrap();
        let layout = PartLayout {
            points: 100,
            part_points: 10,
            parts: 10,
        };
        let own = [
            "part-00000-of-00010.parquet",
            "part-00009-of-00010.parquet",
            "_SUCCESS",
            "_SUCCESS.tmp4242",
            ".DS_Store",
        ];
        let foreign = [
            "part-00011-of-00012.parquet",
            "part-00010-of-00010.parquet",
            "part-0004-of-0010.parquet",
            "part-00004-of-00010 (copy).parquet",
            "extra.parquet",
            "notes.txt",
            ".hidden.parquet",
        ];
        for n in own.iter().chain(&foreign) {
            std::fs::write(points.join(n), n.as_bytes()).unwrap();
        }
        // a name already taken in the stray folder
        std::fs::create_dir_all(stray_dir(dir)).unwrap();
        std::fs::write(stray_dir(dir).join("extra.parquet"), b"first").unwrap();
        let found = foreign_entries(&points, &layout).unwrap();
        let mut want: Vec<PathBuf> = foreign.iter().map(|n| points.join(n)).collect();
        want.push(points.join("older"));
        want.sort();
        assert_eq!(found, want);
        let mut w = Warnings::default();
        move_aside(dir, &found, "not a part of this sweep", &mut w).unwrap();
        assert_eq!(w.0.len(), foreign.len() + 1);
        for n in foreign {
            assert!(!points.join(n).exists(), "{n} left in points/");
            assert!(
                w.0.iter().any(|l| l.contains(n)),
                "{n} not named: {:?}",
                w.0
            );
        }
        let mut left: Vec<String> = std::fs::read_dir(&points)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let mut own_sorted = own.map(String::from).to_vec();
        own_sorted.sort();
        assert_eq!(left, own_sorted);
        // nothing lost: the earlier stray kept, the new one beside it
        let stray = stray_dir(dir);
        assert_eq!(
            std::fs::read(stray.join("extra.parquet")).unwrap(),
            b"first"
        );
        assert_eq!(
            std::fs::read(stray.join("extra.parquet.1")).unwrap(),
            b"extra.parquet"
        );
        assert!(stray.join("older").is_dir());
        assert!(foreign_entries(&points, &layout).unwrap().is_empty());
    }

    #[test]
    fn the_layout_names_and_counts_the_parts_as_the_plan_does() {
        let tmp = tempfile::tempdir().unwrap();
        for (samples, part_points) in [(100u64, 10u64), (95, 10), (7, 100), (123_456, 1)] {
            let path = tmp.path().join("mc.yaml");
            std::fs::write(
                &path,
                format!(
                    "name: names\nseed: 1\nsimulation: {{dt_s: 1.0e-5}}\n\
                     output: {{part_points: {part_points}}}\ndesign:\n  monte_carlo:\n    \
                     samples: {samples}\n    variables:\n      \
                     speed_rpm: {{uniform: {{min: 1500, max: 3000}}}}\n"
                ),
            )
            .unwrap();
            let plan = super::super::load_plan(&path, Some(tmp.path())).unwrap();
            let layout = super::super::folder::layout_of(&plan);
            assert_eq!(PartLayout::of(&plan.resolved), Some(layout));
            for k in [0, plan.parts() / 2, plan.parts() - 1] {
                assert_eq!(layout.part_name(k), plan.part_name(k));
                assert_eq!(layout.part_range(k), <[u64; 2]>::from(plan.part_range(k)));
                assert_eq!(layout.part_of(&plan.part_name(k)), Some(k));
            }
            assert_eq!(layout.part_of(&format!("x{}", plan.part_name(0))), None);
        }
    }
}
