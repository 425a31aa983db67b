//! One part file of a sweep dataset being written: a [`TableSink`] from `DIR/<name>.partial`
//! (beside `DIR/points/`, see [`staging_path`]) to `DIR/points/<name>`, whose failures say
//! which part was removed and, when the filesystem is full, how much room a part needs.

use std::path::Path;

use arrow::datatypes::Field;
use arrow::record_batch::RecordBatch;

use super::layout::{points_dir, staging_path};
use super::sink::{FolderNotFlushed, Table, TableSink, Written};
use super::write::{chain_words, human_bytes, no_room, NoRoom};

/// A part file being written (under `DIR/<name>.partial` until [`PartWriter::finish`] renames
/// it to `DIR/points/<name>`).
pub(crate) struct PartWriter {
    sink: TableSink,
    /// Rows the part will hold (for the space a part needs when the disk is full).
    rows: u64,
    /// The size of a part of this sweep already written \[bytes\], if any (for the space a
    /// part needs when the disk is full).
    known_bytes: Option<u64>,
    /// Bytes of the file's key–value metadata (held twice: in the file and in its schema).
    metadata_bytes: u64,
}

/// Bytes a part file spends on each column besides its values (the column chunk's metadata,
/// statistics and page headers). Measured: a part of 10 rows and about 70 columns (a
/// two-variable Monte Carlo sweep) is 40,817 bytes, of which about 5.6 kB are values and
/// 1.9 kB metadata.
const COLUMN_OVERHEAD_BYTES: u64 = 470;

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
        let metadata_bytes = metadata
            .iter()
            .map(|(k, v)| (k.len() + v.len()) as u64)
            .sum();
        Ok(Self {
            sink,
            rows,
            known_bytes,
            metadata_bytes,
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
        let need = self.need();
        let Self { sink, .. } = self;
        let partial = sink.partial().to_path_buf();
        let written: Written = sink
            .finish_with(|w| record(w.bytes, &w.xxh64))
            .map_err(|e| {
                if e.downcast_ref::<FolderNotFlushed>().is_some() {
                    // the part is whole under its final name
                    e
                } else {
                    part_failed(&partial, e, need)
                }
            })?;
        Ok(written.bytes)
    }

    /// The error of a failed write (the sink has removed the partial file).
    fn failed(&self, e: anyhow::Error) -> anyhow::Error {
        part_failed(self.sink.partial(), e, self.need())
    }

    /// The bytes a part of this sweep needs: the size of one already written, else an
    /// estimate (8 bytes a value, [`COLUMN_OVERHEAD_BYTES`] a column, the metadata twice).
    fn need(&self) -> u64 {
        let cols = self.sink.schema().fields().len() as u64;
        self.known_bytes.unwrap_or(
            self.rows * cols * 8 + cols * COLUMN_OVERHEAD_BYTES + 2 * self.metadata_bytes,
        )
    }
}

/// The error of a failed write of the part at `partial` (removed): names it, with the space
/// a part needs (`need` \[bytes\]) when the filesystem is full or the file-size limit
/// (`ulimit -f`) is reached.
fn part_failed(partial: &Path, e: anyhow::Error, need: u64) -> anyhow::Error {
    let space = match no_room(&e) {
        Some(NoRoom::Full) => format!(
            "; the filesystem is full: a part of this sweep needs about {} free, then \
             `--resume` continues",
            human_bytes(need)
        ),
        Some(NoRoom::SizeLimit) => format!(
            "; the file-size limit (`ulimit -f`) is reached: a part of this sweep needs about \
             {}; raise the limit (or lower output.part_points), then `--resume` continues",
            human_bytes(need)
        ),
        None => String::new(),
    };
    anyhow::anyhow!(
        "cannot write the part {} (removed): {}{space}",
        partial.display(),
        chain_words(&e)
    )
}
