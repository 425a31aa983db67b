//! What a run finds in its folder and what it leaves there: the files of an earlier run
//! (removed by `--overwrite`, which moves anything else in `points/` aside, see [`stray`]),
//! and, after a run that failed before it wrote anything (a full disk, a file-size limit),
//! nothing: not the engine's state folder, nor the folder itself when the run made it.
//!
//! [`stray`]: super::stray

use std::fs::File;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::record;
use super::stray;
use crate::dataset::layout::{
    dataset_layout, foreign_entries, is_success_file, points_dir, some_names, PartLayout,
};
use crate::plan::Plan;
use crate::progress::Progress;

/// Output files of an earlier run beside `dir/points`: partial files, sweep.yaml and
/// summaries (and the part files of the flat layout of drivesweep 0.1).
pub(super) fn dataset_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))? {
        let p = e?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        // (a part beside sweep.yaml is one of the flat layout of drivesweep 0.1)
        if (name.starts_with("part-")
            && (name.ends_with(".parquet.partial") || name.ends_with(".parquet")))
            || name == "sweep.yaml"
            || (name.starts_with("summary") && name.ends_with(".json"))
        {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Whether `dir/points` holds a file named like a part (`part-*.parquet`).
pub(super) fn has_part_files(dir: &Path) -> bool {
    std::fs::read_dir(points_dir(dir)).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            e.file_name()
                .to_str()
                .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet"))
        })
    })
}

/// The part layout of `plan`: its points, points per part and parts.
pub(super) fn layout_of(plan: &Plan) -> PartLayout {
    PartLayout {
        points: plan.points,
        part_points: plan.part_points,
        parts: plan.parts(),
    }
}

/// Words for what the entries of `points/` that a run of `layout` finds there are not.
pub(super) fn not_a_part(layout: &PartLayout) -> String {
    format!(
        "not a part of this sweep ({} part{}, {} …)",
        layout.parts,
        if layout.parts == 1 { "" } else { "s" },
        layout.part_name(0)
    )
}

/// `--overwrite`: removes the earlier run's dataset from `dir` (its files beside `points/`,
/// the parts and `_SUCCESS` its `sweep.yaml` accounts for, its completion records), and moves
/// anything else in `dir/points` aside ([`stray::move_aside`]). In a folder without a
/// `sweep.yaml` (no dataset), files of a sweep's names beside `points/` are removed and named.
pub(super) fn clear_for_overwrite(dir: &Path, progress: &mut dyn Progress) -> anyhow::Result<()> {
    let earlier = dataset_layout(dir).ok().flatten();
    let had_sweep_yaml = dir.join("sweep.yaml").is_file();
    let points = points_dir(dir);
    let mut removed = Vec::new();
    for f in dataset_files(dir)? {
        std::fs::remove_file(&f).with_context(|| format!("cannot remove {}", f.display()))?;
        removed.push(f);
    }
    // with no layout to account for them, every file of points/ but _SUCCESS is moved aside
    let layout = earlier.unwrap_or(PartLayout {
        points: 0,
        part_points: 1,
        parts: 0,
    });
    let foreign = foreign_entries(&points, &layout)?;
    if points.is_dir() {
        for e in std::fs::read_dir(&points)
            .with_context(|| format!("cannot list {}", points.display()))?
        {
            let e = e?;
            let is_file = e.file_type().is_ok_and(|t| !t.is_dir());
            let name = e.file_name();
            let name = name.to_str().unwrap_or("");
            // the earlier run's own files (a hidden file of no reader's is let be)
            if is_file && (is_success_file(name) || layout.part_of(name).is_some()) {
                let p = e.path();
                std::fs::remove_file(&p)
                    .with_context(|| format!("cannot remove {}", p.display()))?;
            }
        }
    }
    let why = match earlier {
        Some(l) => format!(
            "not a part of the dataset being replaced ({} part{}, {} …)",
            l.parts,
            if l.parts == 1 { "" } else { "s" },
            l.part_name(0)
        ),
        None => format!(
            "not a part of a dataset ({} holds no sweep.yaml)",
            dir.display()
        ),
    };
    stray::move_aside(dir, &foreign, &why, progress)?;
    if !had_sweep_yaml && !removed.is_empty() {
        progress.warning(&format!(
            "--overwrite: {} held no sweep.yaml; removed {} (the names of a sweep's files)",
            dir.display(),
            some_names(&removed, 10)
        ));
    }
    let records = record::records_dir(dir);
    if records.exists() {
        std::fs::remove_dir_all(&records)
            .with_context(|| format!("cannot remove {}", records.display()))?;
    }
    Ok(())
}

/// Whether `name`, in a dataset's state folder, is one of the folder's lock files.
fn is_lock_file(name: &str) -> bool {
    name == "lock" || name.starts_with("lock-shard-")
}

/// After a failed run: removes the state folder `dir/.drivesweep/` when `dir` holds nothing
/// else and the state folder nothing but lock files (and an empty `parts/`), unless another
/// run holds the folder; then `dir` itself when the run `created` it and it is empty. Best
/// effort: what cannot be removed stays.
pub(super) fn forget_failed_run(dir: &Path, created: bool) {
    let only_state = std::fs::read_dir(dir).is_ok_and(|mut entries| {
        entries.all(|e| e.is_ok_and(|e| e.file_name() == record::STATE_DIR))
    });
    if !only_state {
        return;
    }
    let state = dir.join(record::STATE_DIR);
    if state.exists() {
        let only_locks = std::fs::read_dir(&state).is_ok_and(|mut entries| {
            entries.all(|e| {
                e.is_ok_and(|e| {
                    let name = e.file_name();
                    let name = name.to_str().unwrap_or("");
                    is_lock_file(name)
                        || (name == "parts"
                            && std::fs::read_dir(e.path()).is_ok_and(|mut p| p.next().is_none()))
                })
            })
        });
        if !only_locks {
            return;
        }
        // (held while the folder goes: no other run takes it meanwhile)
        let lock = File::open(state.join("lock")).ok();
        if lock.as_ref().is_some_and(|f| f.try_lock().is_err()) {
            return;
        }
        if std::fs::remove_dir_all(&state).is_err() {
            return;
        }
        drop(lock);
    }
    if created {
        let _ = std::fs::remove_dir(dir);
    }
}

/// The error of a lock that could not be taken for a reason of its own (an I/O error, a full
/// disk), naming the folder of the lock files; a folder in use, or any error that says where
/// it arose, is returned as it is.
pub(super) fn lock_error(dir: &Path, e: anyhow::Error) -> anyhow::Error {
    // a bare I/O error, with no context saying which file
    let bare = e
        .downcast_ref::<std::io::Error>()
        .is_some_and(|io| io.to_string() == e.to_string());
    if bare {
        let state = dir.join(record::STATE_DIR);
        e.context(format!(
            "cannot write the lock files in {}",
            state.display()
        ))
    } else {
        e
    }
}
