//! Completion records: the proof that a part file is whole.
//!
//! When a part is complete its writer records, in `.drivesweep/parts/<part>.json` beside the
//! dataset, the points it holds, its size in bytes and the XXH64 hash of its bytes (hashed as
//! they are written). The record is written and flushed to disk before the part is renamed
//! to its final name, so a part under its final name always has one. `--resume` keeps a part
//! only when the file still matches its record and its `point_id` column is exactly its
//! points in order; anything else (truncated, overwritten, appended to, swapped with another
//! part, written by an engine without records) is redone.

use std::fs::File;
use std::hash::Hasher;
use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::{Deserialize, Serialize};
use twox_hash::XxHash64;

use crate::dataset::write::write_atomically;

pub use crate::dataset::layout::STATE_DIR;

/// What a complete part holds, as recorded when it was written.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartRecord {
    /// File name of the part.
    pub part: String,
    /// Its points, `[first, end)`.
    pub points: [u64; 2],
    /// Its rows (one per point).
    pub rows: u64,
    /// Its size \[bytes\].
    pub bytes: u64,
    /// XXH64 (seed 0) of its bytes, 16 hex digits.
    pub xxh64: String,
}

/// Folder of the completion records of the parts in `dir`.
pub fn records_dir(dir: &Path) -> PathBuf {
    dir.join(STATE_DIR).join("parts")
}

/// Path of the completion record of the part `part_name` in `dir`.
pub fn record_path(dir: &Path, part_name: &str) -> PathBuf {
    records_dir(dir).join(format!("{part_name}.json"))
}

impl PartRecord {
    /// Writes the record (through a temporary name, flushed to disk).
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let folder = records_dir(dir);
        std::fs::create_dir_all(&folder)
            .with_context(|| format!("cannot create {}", folder.display()))?;
        write_atomically(
            &record_path(dir, &self.part),
            &serde_json::to_vec_pretty(self)?,
        )
    }

    /// Reads the record of `part_name` in `dir`; `None` when there is none.
    pub fn read(dir: &Path, part_name: &str) -> anyhow::Result<Option<Self>> {
        let path = record_path(dir, part_name);
        match std::fs::read(&path) {
            Ok(bytes) => Ok(Some(serde_json::from_slice(&bytes).with_context(|| {
                format!("the completion record {} is unreadable", path.display())
            })?)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
        }
    }
}

/// Size \[bytes\] and XXH64 (16 hex digits) of the file at `path`.
pub fn hash_file(path: &Path) -> std::io::Result<(u64, String)> {
    let mut file = File::open(path)?;
    let mut hasher = XxHash64::with_seed(0);
    let mut buf = vec![0u8; 1 << 16];
    let mut bytes = 0u64;
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.write(&buf[..n]);
        bytes += n as u64;
    }
    Ok((bytes, format!("{:016x}", hasher.finish())))
}

/// Why a part file on disk does not prove whole against its record (`None`: it does, as far
/// as size and bytes go; its rows are checked by the reader).
pub fn damage(
    path: &Path,
    expected: Option<&PartRecord>,
    points: [u64; 2],
    rows: u64,
) -> Option<String> {
    let Some(record) = expected else {
        return Some(
            "it has no completion record (it was written by an engine that kept none, or the \
             run stopped between recording and renaming it)"
                .to_string(),
        );
    };
    if record.points != points {
        return Some(format!(
            "its record is for points {}..{}, not {}..{}",
            record.points[0], record.points[1], points[0], points[1]
        ));
    }
    if record.rows != rows {
        return Some(format!(
            "it holds {rows} rows where its record says {} were written",
            record.rows
        ));
    }
    match hash_file(path) {
        Err(e) => Some(format!("it cannot be read: {e}")),
        Ok((bytes, _)) if bytes != record.bytes => Some(format!(
            "it is {bytes} bytes long where {} were written",
            record.bytes
        )),
        Ok((_, hash)) if hash != record.xxh64 => Some(format!(
            "its bytes differ from those written (XXH64 {hash}, recorded {})",
            record.xxh64
        )),
        Ok(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::sink::HashingFile;
    use std::io::Write;

    #[test]
    fn the_streamed_hash_is_the_hash_of_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x");
        let mut w = HashingFile::new(File::create(&path).unwrap());
        for chunk in [&b"driveline "[..], b"", b"vibration", &[7u8; 70_000]] {
            w.write_all(chunk).unwrap();
        }
        let written = w.sync_and_finish().unwrap();
        assert_eq!(written, hash_file(&path).unwrap());
        assert_eq!(written.0, 19 + 70_000);
    }

    #[test]
    fn a_part_proves_whole_only_against_its_own_record() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("part-00000-of-00002.parquet");
        std::fs::write(&path, b"0123456789").unwrap();
        let (bytes, xxh64) = hash_file(&path).unwrap();
        let record = PartRecord {
            part: "part-00000-of-00002.parquet".into(),
            points: [0, 5],
            rows: 5,
            bytes,
            xxh64,
        };
        record.write(dir.path()).unwrap();
        let read = PartRecord::read(dir.path(), &record.part).unwrap();
        assert_eq!(read.as_ref(), Some(&record));
        assert_eq!(damage(&path, read.as_ref(), [0, 5], 5), None);
        assert!(damage(&path, None, [0, 5], 5)
            .unwrap()
            .contains("no completion record"));
        assert!(damage(&path, Some(&record), [5, 10], 5)
            .unwrap()
            .contains("record is for points 0..5, not 5..10"));
        // the right points, a row short: said as rows, not "points 0..5, not 0..5"
        assert_eq!(
            damage(&path, Some(&record), [0, 5], 4).unwrap(),
            "it holds 4 rows where its record says 5 were written"
        );
        // one byte changed, same length
        std::fs::write(&path, b"0123456780").unwrap();
        assert!(damage(&path, Some(&record), [0, 5], 5)
            .unwrap()
            .contains("differ"));
        // appended to
        std::fs::write(&path, b"01234567890").unwrap();
        assert!(damage(&path, Some(&record), [0, 5], 5)
            .unwrap()
            .contains("11 bytes"));
        std::fs::remove_file(&path).unwrap();
        assert!(damage(&path, Some(&record), [0, 5], 5)
            .unwrap()
            .contains("cannot be read"));
    }
}
