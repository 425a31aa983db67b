//! The one Parquet writer of the engine: every table drivesweep writes (a sweep's parts, a
//! simulation's time series, an optimisation's generations and Pareto front, the critical
//! speeds of a Campbell diagram, the Sobol indices) goes through a [`TableSink`].
//!
//! A sink is begun with a [`Table`] (its columns, each float column with its unit in the
//! field metadata `unit`, and the file's key–value metadata), is given record batches, and is
//! finished: the file is written under a partial name, flushed to disk, renamed to its final
//! name and the folder flushed after it, so the final name only ever holds a whole file. A
//! sink dropped or failed before it is finished removes its partial file.

use std::collections::HashMap;
use std::fs::File;
use std::hash::Hasher;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use twox_hash::XxHash64;

/// The field metadata key that holds a column's unit (`-` for a dimensionless one).
pub(crate) const UNIT_KEY: &str = "unit";

/// A column `name` of type `data_type` whose field metadata holds its `unit`.
pub(crate) fn unit_field(name: &str, data_type: DataType, nullable: bool, unit: &str) -> Field {
    Field::new(name, data_type, nullable)
        .with_metadata(HashMap::from([(UNIT_KEY.to_string(), unit.to_string())]))
}

/// `<path>.partial`: where a file is written until it is complete.
pub(crate) fn partial_path(path: &Path) -> PathBuf {
    let mut partial = path.as_os_str().to_owned();
    partial.push(".partial");
    PathBuf::from(partial)
}

/// The error of a folder that could not be flushed to disk after a file was renamed into it:
/// the file is whole under its final name, but the rename may not survive a crash.
#[derive(Debug, thiserror::Error)]
#[error("cannot flush the folder {} to disk", folder.display())]
pub(crate) struct FolderNotFlushed {
    /// The folder.
    pub folder: PathBuf,
    /// Why.
    #[source]
    pub source: std::io::Error,
}

/// Flushes to disk the folder entry of `path` (so a rename into that folder survives a crash);
/// the error is a [`FolderNotFlushed`].
pub(crate) fn sync_parent(path: &Path) -> anyhow::Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    File::open(parent)
        .and_then(|d| d.sync_all())
        .map_err(|source| {
            FolderNotFlushed {
                folder: parent.to_path_buf(),
                source,
            }
            .into()
        })
}

/// Writer properties of every drivesweep Parquet file: Snappy compression, `metadata` as the
/// file's key–value metadata, and row groups of at most `max_rows` rows when given.
pub(crate) fn writer_properties(
    metadata: &[(String, String)],
    max_rows: Option<usize>,
) -> WriterProperties {
    let mut b = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_key_value_metadata(Some(
            metadata
                .iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ));
    if max_rows.is_some() {
        b = b.set_max_row_group_row_count(max_rows);
    }
    b.build()
}

/// What a table is, before its rows: its columns and its file's metadata.
#[derive(Debug, Clone)]
pub(crate) struct Table {
    fields: Vec<Field>,
    metadata: Vec<(String, String)>,
    schema_metadata: bool,
    max_row_group_rows: Option<usize>,
}

impl Table {
    /// A table of the columns `fields` (made with [`unit_field`] where a column has a unit;
    /// every float column must have one); `metadata` is the file's key–value metadata, and
    /// the Arrow schema's metadata too.
    pub(crate) fn new(fields: Vec<Field>, metadata: &[(String, String)]) -> Self {
        Self {
            fields,
            metadata: metadata.to_vec(),
            schema_metadata: true,
            max_row_group_rows: None,
        }
    }

    /// The same table with its metadata in the file's key–value metadata only, not in the
    /// Arrow schema (the form `critical_speeds.parquet` has always had).
    pub(crate) fn metadata_in_file_only(mut self) -> Self {
        self.schema_metadata = false;
        self
    }

    /// The same table written in row groups of at most `rows` rows.
    pub(crate) fn row_groups_of(mut self, rows: usize) -> Self {
        self.max_row_group_rows = Some(rows);
        self
    }

    /// The Arrow schema of the table; an error naming a float column without a unit.
    pub(crate) fn schema(&self) -> anyhow::Result<SchemaRef> {
        if let Some(f) = self.fields.iter().find(|f| {
            matches!(f.data_type(), DataType::Float64 | DataType::Float32)
                && !f.metadata().contains_key(UNIT_KEY)
        }) {
            anyhow::bail!(
                "internal: column `{}` has no unit (field metadata `{UNIT_KEY}`)",
                f.name()
            );
        }
        let schema = Schema::new(self.fields.clone());
        Ok(Arc::new(if self.schema_metadata {
            schema.with_metadata(self.metadata.iter().cloned().collect::<HashMap<_, _>>())
        } else {
            schema
        }))
    }
}

/// A finished table: where it lies and what was written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Written {
    /// Its final path.
    pub path: PathBuf,
    /// Rows written.
    pub rows: u64,
    /// Its size \[bytes\].
    pub bytes: u64,
    /// XXH64 (seed 0) of its bytes, 16 hex digits.
    pub xxh64: String,
}

/// A Parquet table being written: begun ([`TableSink::begin`]), given record batches
/// ([`TableSink::write_batch`]) and finished ([`TableSink::finish`]). Until it is finished
/// the data lie under its partial path; a sink dropped unfinished, or one whose write failed,
/// removes that file, so no incomplete file is ever left under the final name.
pub(crate) struct TableSink {
    writer: Option<ArrowWriter<HashingFile>>,
    schema: SchemaRef,
    partial: PathBuf,
    path: PathBuf,
    rows: u64,
}

impl TableSink {
    /// Begins the table `table` at `path`, written to `partial` (a path on the same
    /// filesystem, so the final rename is atomic) until it is finished.
    pub(crate) fn begin(path: &Path, partial: &Path, table: &Table) -> anyhow::Result<Self> {
        let schema = table.schema()?;
        let file = File::create(partial)
            .with_context(|| format!("cannot create {}", partial.display()))?;
        let props = writer_properties(&table.metadata, table.max_row_group_rows);
        let mut sink = Self {
            writer: None,
            schema: schema.clone(),
            partial: partial.to_path_buf(),
            path: path.to_path_buf(),
            rows: 0,
        };
        match ArrowWriter::try_new(HashingFile::new(file), schema, Some(props)) {
            Ok(w) => sink.writer = Some(w),
            Err(e) => {
                // (`sink` holds no writer yet, so its drop would leave the file)
                sink.abort();
                return Err(e.into());
            }
        }
        Ok(sink)
    }

    /// The Arrow schema every batch must have.
    pub(crate) fn schema(&self) -> &SchemaRef {
        &self.schema
    }

    /// Where the data lie until the table is finished.
    pub(crate) fn partial(&self) -> &Path {
        &self.partial
    }

    /// Writes `batch`, which must have [`TableSink::schema`]. On failure the partial file is
    /// removed and the sink is closed.
    pub(crate) fn write_batch(&mut self, batch: &RecordBatch) -> anyhow::Result<()> {
        let Some(w) = self.writer.as_mut() else {
            anyhow::bail!("{} is closed", self.partial.display());
        };
        let written = if batch.schema_ref() != &self.schema {
            Err(anyhow::anyhow!(
                "internal: a batch of another schema than that of {}",
                self.path.display()
            ))
        } else {
            w.write(batch).map_err(anyhow::Error::from)
        };
        if let Err(e) = written {
            self.abort();
            return Err(e);
        }
        self.rows += batch.num_rows() as u64;
        Ok(())
    }

    /// Closes the file, flushes it to disk, renames it to its final name and flushes the
    /// folder. An error before the rename removes the partial file; one after it (the folder
    /// not flushed) is a [`FolderNotFlushed`], the file whole under its final name.
    pub(crate) fn finish(self) -> anyhow::Result<Written> {
        self.finish_with(|_| Ok(()))
    }

    /// [`TableSink::finish`], calling `before_rename` with what was written once the file is
    /// whole on disk and before it takes its final name (to record it, say); an error of
    /// `before_rename` removes the partial file.
    pub(crate) fn finish_with(
        mut self,
        before_rename: impl FnOnce(&Written) -> anyhow::Result<()>,
    ) -> anyhow::Result<Written> {
        let Some(writer) = self.writer.take() else {
            anyhow::bail!("{} is closed", self.partial.display());
        };
        let finished = (|| -> anyhow::Result<Written> {
            let (bytes, xxh64) = writer.into_inner()?.sync_and_finish()?;
            let written = Written {
                path: self.path.clone(),
                rows: self.rows,
                bytes,
                xxh64,
            };
            before_rename(&written)?;
            std::fs::rename(&self.partial, &self.path).map_err(|e| {
                anyhow::anyhow!(e).context(format!(
                    "cannot rename {} to {}",
                    self.partial.display(),
                    self.path.display()
                ))
            })?;
            Ok(written)
        })();
        match finished {
            Ok(written) => {
                sync_parent(&self.path)?;
                Ok(written)
            }
            Err(e) => {
                self.abort();
                Err(e)
            }
        }
    }

    /// Drops the writer and removes the partial file.
    fn abort(&mut self) {
        self.writer = None;
        let _ = std::fs::remove_file(&self.partial);
    }
}

impl Drop for TableSink {
    fn drop(&mut self) {
        if self.writer.is_some() {
            self.abort();
        }
    }
}

/// Writes the one batch `batch` of `table` to `path` through [`partial_path`]`(path)`.
pub(crate) fn write_table(
    path: &Path,
    table: &Table,
    batch: &RecordBatch,
) -> anyhow::Result<Written> {
    write_table_via(path, &partial_path(path), table, batch)
}

/// Writes the one batch `batch` of `table` to `path` through `partial`.
pub(crate) fn write_table_via(
    path: &Path,
    partial: &Path,
    table: &Table,
    batch: &RecordBatch,
) -> anyhow::Result<Written> {
    let mut sink = TableSink::begin(path, partial, table)?;
    sink.write_batch(batch)?;
    sink.finish()
}

/// A file that hashes (XXH64) and counts the bytes written to it.
pub(crate) struct HashingFile {
    file: File,
    hasher: XxHash64,
    bytes: u64,
}

impl HashingFile {
    /// Wraps `file`, which must be empty.
    pub(crate) fn new(file: File) -> Self {
        Self {
            file,
            hasher: XxHash64::with_seed(0),
            bytes: 0,
        }
    }

    /// Flushes the file to disk and returns (bytes written, their XXH64 as 16 hex digits).
    pub(crate) fn sync_and_finish(self) -> std::io::Result<(u64, String)> {
        self.file.sync_all()?;
        Ok((self.bytes, format!("{:016x}", self.hasher.finish())))
    }
}

impl Write for HashingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.hasher.write(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::array::{ArrayRef, Float64Array, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    fn table() -> Table {
        Table::new(
            vec![
                Field::new("point_id", DataType::UInt64, false),
                unit_field("speed_rpm", DataType::Float64, false, "rpm"),
            ],
            &[("drivesweep.name".to_string(), "t".to_string())],
        )
        .row_groups_of(2)
    }

    fn batch(schema: &SchemaRef, a: u64, b: u64) -> RecordBatch {
        let ids: ArrayRef = Arc::new(UInt64Array::from_iter_values(a..b));
        let rpm: ArrayRef = Arc::new(Float64Array::from_iter_values(
            (a..b).map(|i| 1000.0 + i as f64),
        ));
        RecordBatch::try_new(schema.clone(), vec![ids, rpm]).unwrap()
    }

    #[test]
    fn a_finished_table_is_whole_and_carries_its_units_and_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut sink = TableSink::begin(&path, &partial_path(&path), &table()).unwrap();
        let schema = sink.schema().clone();
        sink.write_batch(&batch(&schema, 0, 3)).unwrap();
        sink.write_batch(&batch(&schema, 3, 5)).unwrap();
        assert!(!path.exists(), "no file under the final name before finish");
        assert!(partial_path(&path).exists());
        let written = sink.finish().unwrap();
        assert!(!partial_path(&path).exists());
        assert_eq!(written.rows, 5);
        assert_eq!(
            (written.bytes, written.xxh64.clone()),
            crate::run::record::hash_file(&path).unwrap()
        );
        let reader = ParquetRecordBatchReaderBuilder::try_new(File::open(&path).unwrap()).unwrap();
        let kv = reader
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .unwrap();
        assert!(kv
            .iter()
            .any(|k| k.key == "drivesweep.name" && k.value.as_deref() == Some("t")));
        assert_eq!(reader.metadata().num_row_groups(), 3);
        let s = reader.schema().clone();
        assert_eq!(s.metadata().get("drivesweep.name").unwrap(), "t");
        assert_eq!(
            s.field_with_name("speed_rpm")
                .unwrap()
                .metadata()
                .get(UNIT_KEY),
            Some(&"rpm".to_string())
        );
        let rows: usize = reader.build().unwrap().map(|b| b.unwrap().num_rows()).sum();
        assert_eq!(rows, 5);
    }

    #[test]
    fn an_unfinished_table_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut sink = TableSink::begin(&path, &partial_path(&path), &table()).unwrap();
        let schema = sink.schema().clone();
        sink.write_batch(&batch(&schema, 0, 3)).unwrap();
        drop(sink);
        assert!(!path.exists());
        assert!(!partial_path(&path).exists());
        // a failing step before the rename removes the partial file too
        let sink = TableSink::begin(&path, &partial_path(&path), &table()).unwrap();
        let e = sink
            .finish_with(|_| anyhow::bail!("no record"))
            .unwrap_err();
        assert_eq!(e.to_string(), "no record");
        assert!(!path.exists());
        assert!(!partial_path(&path).exists());
    }

    #[test]
    fn a_table_the_parquet_writer_cannot_begin_leaves_no_partial_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        // Parquet writes no empty struct: the writer refuses the schema once the file exists
        let empty = Field::new("s", DataType::Struct(Default::default()), true);
        let e = TableSink::begin(&path, &partial_path(&path), &Table::new(vec![empty], &[]))
            .err()
            .expect("an empty struct column is refused");
        assert!(!partial_path(&path).exists(), "partial left: {e}");
        assert!(!path.exists());
    }

    #[test]
    fn a_batch_of_another_schema_or_a_float_without_unit_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let bare = Table::new(vec![Field::new("x", DataType::Float64, false)], &[]);
        let e = TableSink::begin(&path, &partial_path(&path), &bare)
            .err()
            .unwrap();
        assert!(e.to_string().contains("column `x` has no unit"), "{e}");
        assert!(!partial_path(&path).exists());
        let mut sink = TableSink::begin(&path, &partial_path(&path), &table()).unwrap();
        let other = Arc::new(Schema::new(vec![Field::new("y", DataType::UInt64, false)]));
        let b = RecordBatch::try_new(
            other,
            vec![Arc::new(UInt64Array::from(vec![1u64])) as ArrayRef],
        )
        .unwrap();
        assert!(sink.write_batch(&b).is_err());
        assert!(!partial_path(&path).exists());
        assert!(sink.finish().is_err());
        assert!(!path.exists());
    }
}
