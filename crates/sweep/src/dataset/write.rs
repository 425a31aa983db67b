//! Files written whole or not at all: bytes through a temporary name ([`write_atomically`]),
//! and float64 tables to Parquet, each column with its unit in the Arrow field metadata
//! ([`F64TableWriter`], on the crate's one table writer).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array};
use arrow::datatypes::{DataType, Field};
use arrow::record_batch::RecordBatch;

use super::sink::{partial_path, sync_parent, unit_field, FolderNotFlushed, Table, TableSink};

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
        let need = human_bytes(bytes.len() as u64);
        return Err(anyhow::anyhow!(
            "cannot write {} ({} bytes, removed): {e}{}",
            tmp.display(),
            bytes.len(),
            match no_room_io(&e) {
                Some(NoRoom::Full) => format!("; free at least {need} on that filesystem"),
                Some(NoRoom::SizeLimit) =>
                    format!("; the file-size limit (`ulimit -f`) is below {need}: raise it"),
                None => String::new(),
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

/// Why a write found no room for its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NoRoom {
    /// The filesystem is full, or the user's disk quota used up (ENOSPC, EDQUOT).
    Full,
    /// The file-size limit of the process (`ulimit -f`, RLIMIT_FSIZE) is reached (EFBIG).
    SizeLimit,
}

/// Why the I/O error `e` found no room, if that is what it says.
pub(crate) fn no_room_io(e: &std::io::Error) -> Option<NoRoom> {
    match e.kind() {
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded => Some(NoRoom::Full),
        std::io::ErrorKind::FileTooLarge => Some(NoRoom::SizeLimit),
        _ => None,
    }
}

/// Why the error `e` found no room, if anything in its chain says so (an I/O error, or a
/// Parquet error that holds one as text).
pub(crate) fn no_room(e: &anyhow::Error) -> Option<NoRoom> {
    e.chain().find_map(|c| {
        c.downcast_ref::<std::io::Error>()
            .and_then(no_room_io)
            .or_else(|| {
                let text = c.to_string();
                if text.contains("No space left on device") || text.contains("Disk quota exceeded")
                {
                    Some(NoRoom::Full)
                } else if text.contains("File too large") {
                    Some(NoRoom::SizeLimit)
                } else {
                    None
                }
            })
    })
}

/// The messages of `e`'s chain joined by `: `, without a cause that repeats the message
/// above it (a Parquet error quoting the I/O error it wraps).
pub(crate) fn chain_words(e: &anyhow::Error) -> String {
    let mut why: Vec<String> = Vec::new();
    for c in e.chain().map(|c| c.to_string()) {
        if !why.last().is_some_and(|w| w.contains(&c)) {
            why.push(c);
        }
    }
    why.join(": ")
}

/// The error of a failed write of the table whose partial file `partial` was removed: names
/// it, and says when the filesystem was full or the file-size limit reached.
pub(crate) fn table_failed(partial: &Path, e: anyhow::Error) -> anyhow::Error {
    let room = match no_room(&e) {
        Some(NoRoom::Full) => "; the filesystem is full: free some space on it and run again",
        Some(NoRoom::SizeLimit) => {
            "; the file-size limit (`ulimit -f`) is reached: raise it and run again"
        }
        None => "",
    };
    anyhow::anyhow!(
        "cannot write {} (removed): {}{room}",
        partial.display(),
        chain_words(&e)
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
            self.flush()
                .map_err(|e| table_failed(self.sink.partial(), e))?;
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
        let partial = self.sink.partial().to_path_buf();
        self.flush().map_err(|e| table_failed(&partial, e))?;
        match self.sink.finish() {
            Ok(w) => Ok(w.path),
            // the file is whole under its final name
            Err(e) if e.downcast_ref::<FolderNotFlushed>().is_some() => Err(e),
            Err(e) => Err(table_failed(&partial, e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full filesystem and a file-size limit are told apart, whether the I/O error comes
    /// as it is or as the text of a Parquet error that wraps it; on any machine (a full disk
    /// needs a mount the test may not be allowed, a file-size limit none).
    #[test]
    fn a_full_filesystem_and_a_file_size_limit_are_named_for_what_they_are() {
        let partial = Path::new("/data/out/timeseries.parquet.partial");
        let enospc = std::io::Error::from_raw_os_error(28);
        let efbig = std::io::Error::from_raw_os_error(27);
        let full = table_failed(partial, anyhow::Error::new(enospc)).to_string();
        assert!(
            full.starts_with("cannot write /data/out/timeseries.parquet.partial (removed): ")
                && full.contains("No space left on device")
                && full.ends_with("; the filesystem is full: free some space on it and run again"),
            "{full}"
        );
        let limit = table_failed(partial, anyhow::Error::new(efbig)).to_string();
        assert!(
            limit.contains("File too large") && limit.contains("ulimit -f"),
            "{limit}"
        );
        let wrapped = anyhow::anyhow!("External: No space left on device (os error 28)")
            .context("parquet writer");
        assert_eq!(no_room(&wrapped), Some(NoRoom::Full));
        assert_eq!(
            no_room(&anyhow::anyhow!("External: File too large (os error 27)")),
            Some(NoRoom::SizeLimit)
        );
        assert_eq!(no_room(&anyhow::anyhow!("permission denied")), None);
        // a cause quoted by the error above it is said once
        assert_eq!(
            chain_words(&wrapped),
            "parquet writer: External: No space left on device (os error 28)"
        );
    }
}
