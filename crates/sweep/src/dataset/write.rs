//! Files written whole or not at all: bytes through a temporary name ([`write_atomically`]),
//! and float64 tables to Parquet, each column with its unit in the Arrow field metadata
//! ([`F64TableWriter`], on the crate's one table writer).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array};
use arrow::datatypes::{DataType, Field};
use arrow::record_batch::RecordBatch;

use super::sink::{partial_path, sync_parent, unit_field, Table, TableSink};

/// Writes `bytes` to `path` through a temporary name in the same folder, flushed to disk
/// before it is renamed (and the folder after), so `path` holds either its old content or
/// all of the new. On failure the temporary file is removed and the error names it.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp{}", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let written = (|| {
        let mut f = File::create(&tmp)?;
        std::io::Write::write_all(&mut f, bytes)?;
        f.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(anyhow::anyhow!(
            "cannot write {} ({} bytes): {e}{}",
            tmp.display(),
            bytes.len(),
            if is_out_of_space(&e) {
                format!(
                    "; free at least {} on that filesystem",
                    human_bytes(bytes.len() as u64)
                )
            } else {
                String::new()
            }
        ));
    }
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(anyhow::anyhow!(
            "cannot rename {} to {}: {e}",
            tmp.display(),
            path.display()
        ));
    }
    sync_parent(path)
}

/// Whether an I/O error says the filesystem is full (or a file-size limit is reached).
pub(crate) fn is_out_of_space(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::StorageFull
            | std::io::ErrorKind::QuotaExceeded
            | std::io::ErrorKind::FileTooLarge
    )
}

/// `bytes` as a short human figure: `812 B`, `3.4 kB`, `27.1 MB`, `1.2 GB` (powers of 1000).
pub(crate) fn human_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    if b < 1e3 {
        format!("{bytes} B")
    } else if b < 1e6 {
        format!("{:.1} kB", b / 1e3)
    } else if b < 1e9 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.1} GB", b / 1e9)
    }
}

/// Rows buffered before a row group is written.
pub(crate) const ROWS_PER_BATCH: usize = 16_384;

/// A Parquet file of float64 columns, written in row groups as rows arrive.
///
/// The data go to `<path>.partial`; [`F64TableWriter::finish`] closes the file and renames it
/// to `path` (through the crate's one table writer, which flushes it to disk first). A writer
/// dropped unfinished removes its partial file, so no incomplete file is ever left under the
/// final name.
pub(crate) struct F64TableWriter {
    sink: TableSink,
    columns: Vec<Vec<f64>>,
    rows: u64,
}

impl F64TableWriter {
    /// Creates the writer: `columns` are (name, unit) pairs; `metadata` goes into the file's
    /// key–value metadata.
    pub(crate) fn create(
        path: &Path,
        columns: &[(String, String)],
        metadata: &[(String, String)],
    ) -> anyhow::Result<Self> {
        let fields: Vec<Field> = columns
            .iter()
            .map(|(name, unit)| unit_field(name, DataType::Float64, false, unit))
            .collect();
        let sink = TableSink::begin(path, &partial_path(path), &Table::new(fields, metadata))?;
        Ok(Self {
            sink,
            columns: vec![Vec::with_capacity(ROWS_PER_BATCH); columns.len()],
            rows: 0,
        })
    }

    /// Appends one row (one value per column, in column order).
    pub(crate) fn push_row(&mut self, row: impl IntoIterator<Item = f64>) -> anyhow::Result<()> {
        let mut n = 0;
        for (col, v) in self.columns.iter_mut().zip(row) {
            col.push(v);
            n += 1;
        }
        anyhow::ensure!(
            n == self.columns.len(),
            "row of {n} values for {} columns",
            self.columns.len()
        );
        self.rows += 1;
        if self.columns[0].len() >= ROWS_PER_BATCH {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> anyhow::Result<()> {
        if self.columns.first().is_none_or(|c| c.is_empty()) {
            return Ok(());
        }
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter_mut()
            .map(|c| Arc::new(Float64Array::from(std::mem::take(c))) as ArrayRef)
            .collect();
        let batch = RecordBatch::try_new(self.sink.schema().clone(), arrays)?;
        self.sink.write_batch(&batch)
    }

    /// Writes the last row group, closes the file, flushes it to disk and renames it to its
    /// final name.
    pub(crate) fn finish(mut self) -> anyhow::Result<PathBuf> {
        self.flush()?;
        Ok(self.sink.finish()?.path)
    }
}
