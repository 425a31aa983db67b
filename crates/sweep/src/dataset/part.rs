//! One part file of a sweep dataset being written: a [`TableSink`] from `DIR/<name>.partial`
//! (beside `DIR/points/`, see [`staging_path`]) to `DIR/points/<name>`, whose failures say
//! which part was removed and, when the filesystem is full, how much room a part needs.

use std::path::Path;

use arrow::datatypes::Field;
use arrow::record_batch::RecordBatch;

use super::layout::{points_dir, staging_path};
use super::sink::{FolderNotFlushed, Table, TableSink, Written};
use super::write::{human_bytes, is_out_of_space};

/// A part file being written (under `DIR/<name>.partial` until [`PartWriter::finish`] renames
/// it to `DIR/points/<name>`).
pub(crate) struct PartWriter {
    sink: TableSink,
    /// Rows the part will hold (for the space a part needs when the disk is full).
    rows: u64,
    /// The size of a part of this sweep already written \[bytes\], if any (for the space a
    /// part needs when the disk is full).
    known_bytes: Option<u64>,
}

impl PartWriter {
    /// Begins the part `name` of the dataset in `dir`: columns `fields`, `metadata` as the
    /// file's (and the Arrow schema's) key–value metadata, row groups of at most
    /// `row_group_rows` rows; `rows` is the number of rows it will hold and `known_bytes` the
    /// size of a part of the same sweep already written \[bytes\], if any.
    pub(crate) fn create(
        dir: &Path,
        name: &str,
        fields: Vec<Field>,
        metadata: &[(String, String)],
        row_group_rows: usize,
        rows: u64,
        known_bytes: Option<u64>,
    ) -> anyhow::Result<Self> {
        let table = Table::new(fields, metadata).row_groups_of(row_group_rows);
        let sink = TableSink::begin(
            &points_dir(dir).join(name),
            &staging_path(dir, name),
            &table,
        )?;
        Ok(Self {
            sink,
            rows,
            known_bytes,
        })
    }

    /// The Arrow schema every batch of the part must have.
    pub(crate) fn schema(&self) -> &arrow::datatypes::SchemaRef {
        self.sink.schema()
    }

    /// Writes one batch of rows; on failure the partial file is removed.
    pub(crate) fn push(&mut self, batch: &RecordBatch) -> anyhow::Result<()> {
        self.sink.write_batch(batch).map_err(|e| self.failed(e))
    }

    /// Closes the part, flushes it to disk, calls `record` with its size \[bytes\] and XXH64
    /// (16 hex digits) and renames it to its final name (then flushes the folder); returns
    /// its size \[bytes\]. On failure the partial file is removed.
    pub(crate) fn finish(
        self,
        record: impl FnOnce(u64, &str) -> anyhow::Result<()>,
    ) -> anyhow::Result<u64> {
        let Self {
            sink,
            rows,
            known_bytes,
        } = self;
        let partial = sink.partial().to_path_buf();
        let cols = sink.schema().fields().len() as u64;
        let written: Written = sink
            .finish_with(|w| record(w.bytes, &w.xxh64))
            .map_err(|e| {
                if e.downcast_ref::<FolderNotFlushed>().is_some() {
                    // the part is whole under its final name
                    e
                } else {
                    part_failed(&partial, e, known_bytes.unwrap_or(rows * cols * 8))
                }
            })?;
        Ok(written.bytes)
    }

    /// The error of a failed write (the sink has removed the partial file).
    fn failed(&self, e: anyhow::Error) -> anyhow::Error {
        let cols = self.sink.schema().fields().len() as u64;
        part_failed(
            self.sink.partial(),
            e,
            self.known_bytes.unwrap_or(self.rows * cols * 8),
        )
    }
}

/// The error of a failed write of the part at `partial` (removed): names it, with the space
/// a part needs (`need` \[bytes\]) when the filesystem is full.
fn part_failed(partial: &Path, e: anyhow::Error, need: u64) -> anyhow::Error {
    let full = e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(is_out_of_space)
            || c.to_string().contains("No space left on device")
            || c.to_string().contains("File too large")
    });
    let space = if full {
        format!(
            "; the filesystem is full: a part of this sweep needs about {} free, then \
             `--resume` continues",
            human_bytes(need)
        )
    } else {
        String::new()
    };
    // the chain without a cause that repeats the message above it
    let mut why: Vec<String> = Vec::new();
    for c in e.chain().map(|c| c.to_string()) {
        if !why.last().is_some_and(|w| w.contains(&c)) {
            why.push(c);
        }
    }
    anyhow::anyhow!(
        "cannot write the part {} (removed): {}{space}",
        partial.display(),
        why.join(": ")
    )
}
