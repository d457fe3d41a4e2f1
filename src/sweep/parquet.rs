//! `results.parquet`: the results table with typed columns, written from the assembled
//! `results.csv` (the chunk format on disk stays CSV) and read back by `merge`, `map` and the
//! resume check.
//!
//! Each column's Parquet type comes from the column registry ([`super::columns::lookup`]):
//! `Number` → DOUBLE, `Integer` → INT64, `Boolean` → BOOLEAN, `Categorical` → dictionary-encoded
//! UTF-8 strings (`regime`, `direction`), `Text` (and columns the registry does not know) →
//! UTF-8 strings. Every column is OPTIONAL: an empty CSV cell (a diverged lane's response
//! metric) is a null. Rows are in the CSV's order, and every number is the `f64` whose shortest
//! round-trip text is the CSV cell, so [`Columns::csv_bytes`] of a read file reproduces the
//! CSV byte for byte. Pages are Snappy-compressed; no Arrow crates are involved.

use crate::error::{Error, Result};
use crate::model::columns::ColumnKind;
use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::path::Path;
use std::sync::Arc;

/// File name of the Parquet results in a run directory.
pub const RESULTS_PARQUET: &str = "results.parquet";
/// File name of the CSV results in a run directory.
pub const RESULTS_CSV: &str = "results.csv";

/// Rows per row group (bounds the writer's memory on million-row sweeps).
const ROW_GROUP: usize = 1 << 18;

/// Which results files a sweep writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ResultsFormat {
    /// `results.csv` only (the default).
    #[default]
    Csv,
    /// `results.parquet` only.
    Parquet,
    /// Both files, with the same rows.
    Both,
}

impl ResultsFormat {
    /// Whether `results.csv` is kept.
    pub fn csv(self) -> bool {
        self != ResultsFormat::Parquet
    }
    /// Whether `results.parquet` is written.
    pub fn parquet(self) -> bool {
        self != ResultsFormat::Csv
    }
}

/// The results file of a run directory: `results.csv` if present, else `results.parquet`.
pub fn results_file(dir: &Path) -> Option<std::path::PathBuf> {
    [RESULTS_CSV, RESULTS_PARQUET]
        .iter()
        .map(|n| dir.join(n))
        .find(|p| p.is_file())
}

/// True when `path` starts with Parquet's magic bytes `PAR1`.
pub fn is_parquet(path: &Path) -> bool {
    use std::io::Read;
    let mut b = [0u8; 4];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut b))
        .is_ok()
        && &b == b"PAR1"
}

/// Physical storage of one column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Storage {
    Double,
    Int64,
    Bool,
    Utf8,
}

fn storage(name: &str) -> (Storage, Option<ColumnKind>) {
    let kind = super::columns::lookup(name).map(|c| c.kind);
    let s = match kind {
        Some(ColumnKind::Number) => Storage::Double,
        Some(ColumnKind::Integer) => Storage::Int64,
        Some(ColumnKind::Boolean) => Storage::Bool,
        Some(ColumnKind::Categorical(_)) | Some(ColumnKind::Text) | None => Storage::Utf8,
    };
    (s, kind)
}

/// One column's values (`None`: a null, an empty CSV cell).
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Real numbers.
    F64(Vec<Option<f64>>),
    /// Integers.
    I64(Vec<Option<i64>>),
    /// Booleans.
    Bool(Vec<Option<bool>>),
    /// Strings (categorical or text).
    Str(Vec<Option<String>>),
}

impl Values {
    fn new(s: Storage) -> Self {
        match s {
            Storage::Double => Values::F64(vec![]),
            Storage::Int64 => Values::I64(vec![]),
            Storage::Bool => Values::Bool(vec![]),
            Storage::Utf8 => Values::Str(vec![]),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::Bool(v) => v.len(),
            Values::Str(v) => v.len(),
        }
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The CSV cell of row `i` (as `results.csv` writes it).
    pub fn csv_cell(&self, i: usize) -> String {
        match self {
            Values::F64(v) => v[i]
                .filter(|x| x.is_finite())
                .map_or(String::new(), |x| format!("{x}")),
            Values::I64(v) => v[i].map_or(String::new(), |x| x.to_string()),
            Values::Bool(v) => v[i].map_or(String::new(), |x| x.to_string()),
            Values::Str(v) => v[i].clone().unwrap_or_default(),
        }
    }

    /// Parses and appends one CSV cell.
    fn push_csv(&mut self, cell: &str, col: &str, row: usize, path: &Path) -> Result<()> {
        let bad = |what: &str| Error::Parse {
            path: path.into(),
            message: format!("row {row}, column {col}: {cell:?} is not {what}"),
        };
        let empty = cell.is_empty();
        match self {
            Values::F64(v) => v.push(if empty {
                None
            } else {
                Some(cell.parse().map_err(|_| bad("a number"))?)
            }),
            Values::I64(v) => v.push(if empty {
                None
            } else {
                Some(cell.parse().map_err(|_| bad("an integer"))?)
            }),
            Values::Bool(v) => v.push(match cell {
                "" => None,
                "true" => Some(true),
                "false" => Some(false),
                _ => return Err(bad("true or false")),
            }),
            Values::Str(v) => v.push((!empty).then(|| cell.to_string())),
        }
        Ok(())
    }

    fn clear(&mut self) {
        match self {
            Values::F64(v) => v.clear(),
            Values::I64(v) => v.clear(),
            Values::Bool(v) => v.clear(),
            Values::Str(v) => v.clear(),
        }
    }
}

/// A results table read column by column.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Column names in file order.
    pub names: Vec<String>,
    /// Each column's values.
    pub values: Vec<Values>,
    /// Rows.
    pub rows: usize,
}

impl Columns {
    /// The values of column `name`.
    pub fn get(&self, name: &str) -> Option<&Values> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.values[i])
    }

    /// The table as `results.csv` bytes (header, then one line per row).
    pub fn csv_bytes(&self) -> Result<Vec<u8>> {
        let err = |e: csv::Error| Error::Other(format!("csv: {e}"));
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.names).map_err(err)?;
        let mut rec = Vec::with_capacity(self.names.len());
        for i in 0..self.rows {
            rec.clear();
            rec.extend(self.values.iter().map(|v| v.csv_cell(i)));
            w.write_record(&rec).map_err(err)?;
        }
        w.into_inner()
            .map_err(|e| Error::Other(format!("csv: {e}")))
    }
}

fn perr(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> Error + '_ {
    move |e| Error::Parse {
        path: path.into(),
        message: format!("parquet: {e}"),
    }
}

/// The Parquet schema of a results header.
fn schema(names: &[String]) -> Result<Type> {
    let mut fields = Vec::with_capacity(names.len());
    for n in names {
        let (s, _) = storage(n);
        let (phys, logical) = match s {
            Storage::Double => (Physical::DOUBLE, None),
            Storage::Int64 => (Physical::INT64, Some(LogicalType::integer(64, true))),
            Storage::Bool => (Physical::BOOLEAN, None),
            Storage::Utf8 => (Physical::BYTE_ARRAY, Some(LogicalType::String)),
        };
        let t = Type::primitive_type_builder(n, phys)
            .with_repetition(Repetition::OPTIONAL)
            .with_logical_type(logical)
            .build()
            .map_err(|e| Error::Other(format!("parquet schema: {e}")))?;
        fields.push(Arc::new(t));
    }
    Type::group_type_builder("gearsweep_results")
        .with_fields(fields)
        .build()
        .map_err(|e| Error::Other(format!("parquet schema: {e}")))
}

/// The column descriptions stored in the file's key-value metadata (`gearsweep.columns`):
/// name, plot label and kind of each column, for notebooks.
fn columns_metadata(names: &[String]) -> String {
    let cols: Vec<serde_json::Value> = names
        .iter()
        .map(|n| {
            let info = super::columns::lookup(n);
            let kind = match info.map(|c| c.kind) {
                Some(ColumnKind::Number) => serde_json::json!("number"),
                Some(ColumnKind::Integer) => serde_json::json!("integer"),
                Some(ColumnKind::Boolean) => serde_json::json!("boolean"),
                Some(ColumnKind::Categorical(c)) => serde_json::json!({ "categorical": c }),
                Some(ColumnKind::Text) | None => serde_json::json!("text"),
            };
            serde_json::json!({
                "name": n,
                "label": super::columns::label(n),
                "kind": kind,
            })
        })
        .collect();
    serde_json::Value::Array(cols).to_string()
}

/// Writes one row group of `cols` (all the same length).
fn write_group<W: std::io::Write + Send>(
    w: &mut SerializedFileWriter<W>,
    cols: &[Values],
    path: &Path,
) -> Result<()> {
    let e = perr(path);
    let mut rg = w.next_row_group().map_err(&e)?;
    for v in cols {
        let mut cw = rg
            .next_column()
            .map_err(&e)?
            .ok_or_else(|| Error::Other("parquet: schema has fewer columns".into()))?;
        fn split<T: Clone>(v: &[Option<T>]) -> (Vec<T>, Vec<i16>) {
            let defs = v.iter().map(|x| i16::from(x.is_some())).collect();
            (v.iter().flatten().cloned().collect(), defs)
        }
        match v {
            Values::F64(v) => {
                let (vals, defs) = split(v);
                cw.typed::<DoubleType>()
                    .write_batch(&vals, Some(&defs), None)
                    .map_err(&e)?;
            }
            Values::I64(v) => {
                let (vals, defs) = split(v);
                cw.typed::<Int64Type>()
                    .write_batch(&vals, Some(&defs), None)
                    .map_err(&e)?;
            }
            Values::Bool(v) => {
                let (vals, defs) = split(v);
                cw.typed::<BoolType>()
                    .write_batch(&vals, Some(&defs), None)
                    .map_err(&e)?;
            }
            Values::Str(v) => {
                let defs: Vec<i16> = v.iter().map(|x| i16::from(x.is_some())).collect();
                let vals: Vec<ByteArray> = v
                    .iter()
                    .flatten()
                    .map(|s| ByteArray::from(s.as_bytes().to_vec()))
                    .collect();
                cw.typed::<ByteArrayType>()
                    .write_batch(&vals, Some(&defs), None)
                    .map_err(&e)?;
            }
        }
        cw.close().map_err(&e)?;
    }
    rg.close().map_err(&e)?;
    Ok(())
}

/// Writes `dest` (atomically) from the results CSV `csv_path`, in its row order; returns rows.
pub fn write_from_csv(csv_path: &Path, dest: &Path) -> Result<usize> {
    let f = std::fs::File::open(csv_path).map_err(|e| Error::io(csv_path, e))?;
    let mut rd = csv::Reader::from_reader(std::io::BufReader::with_capacity(1 << 20, f));
    let cerr = |e: csv::Error| Error::Parse {
        path: csv_path.into(),
        message: e.to_string(),
    };
    let names: Vec<String> = rd
        .headers()
        .map_err(cerr)?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = 0usize;
    crate::io::write_atomic_with(dest, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_dictionary_enabled(true)
            .set_max_row_group_row_count(Some(ROW_GROUP))
            .set_created_by(format!("gearsweep {}", env!("CARGO_PKG_VERSION")))
            .build();
        let mut w = SerializedFileWriter::new(
            std::io::BufWriter::with_capacity(1 << 20, file),
            Arc::new(schema(&names)?),
            Arc::new(props),
        )
        .map_err(perr(tmp))?;
        w.append_key_value_metadata(KeyValue::new(
            "gearsweep.columns".into(),
            columns_metadata(&names),
        ));
        let mut cols: Vec<Values> = names.iter().map(|n| Values::new(storage(n).0)).collect();
        let mut rec = csv::StringRecord::new();
        let mut in_group = 0usize;
        while rd.read_record(&mut rec).map_err(cerr)? {
            if rec.len() != names.len() {
                return Err(Error::Parse {
                    path: csv_path.into(),
                    message: format!(
                        "row {}: {} cells, header has {}",
                        rows + 1,
                        rec.len(),
                        names.len()
                    ),
                });
            }
            for ((v, cell), n) in cols.iter_mut().zip(rec.iter()).zip(&names) {
                v.push_csv(cell, n, rows + 1, csv_path)?;
            }
            rows += 1;
            in_group += 1;
            if in_group == ROW_GROUP {
                write_group(&mut w, &cols, tmp)?;
                cols.iter_mut().for_each(Values::clear);
                in_group = 0;
            }
        }
        if in_group > 0 || rows == 0 {
            write_group(&mut w, &cols, tmp)?;
        }
        let buf = w.into_inner().map_err(perr(tmp))?;
        let file = buf
            .into_inner()
            .map_err(|e| Error::io(tmp, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(tmp, e))
    })?;
    Ok(rows)
}

/// Reads a results Parquet file (any flat file of DOUBLE, INT64, BOOLEAN and string columns).
pub fn read(path: &Path) -> Result<Columns> {
    let e = perr(path);
    let f = std::fs::File::open(path).map_err(|err| Error::io(path, err))?;
    let reader = SerializedFileReader::new(f).map_err(&e)?;
    let schema = reader.metadata().file_metadata().schema_descr_ptr();
    let mut names = Vec::new();
    let mut values = Vec::new();
    for c in schema.columns() {
        if c.max_rep_level() > 0 || c.path().parts().len() != 1 {
            return Err(Error::Parse {
                path: path.into(),
                message: format!("column {}: not a flat results column", c.path()),
            });
        }
        let s = match c.physical_type() {
            Physical::DOUBLE => Storage::Double,
            Physical::INT64 => Storage::Int64,
            Physical::BOOLEAN => Storage::Bool,
            Physical::BYTE_ARRAY => Storage::Utf8,
            t => {
                return Err(Error::Parse {
                    path: path.into(),
                    message: format!("column {}: unsupported type {t}", c.name()),
                })
            }
        };
        names.push(c.name().to_string());
        values.push(Values::new(s));
    }
    let mut rows = 0usize;
    for g in 0..reader.num_row_groups() {
        let rg = reader.get_row_group(g).map_err(&e)?;
        let n = rg.metadata().num_rows() as usize;
        for (j, v) in values.iter_mut().enumerate() {
            let col = rg.get_column_reader(j).map_err(&e)?;
            let optional = schema.column(j).max_def_level() > 0;
            match v {
                Values::F64(out) => read_col::<DoubleType, _>(col, n, optional, out, |x| x, &e)?,
                Values::I64(out) => read_col::<Int64Type, _>(col, n, optional, out, |x| x, &e)?,
                Values::Bool(out) => read_col::<BoolType, _>(col, n, optional, out, |x| x, &e)?,
                Values::Str(out) => read_col::<ByteArrayType, _>(
                    col,
                    n,
                    optional,
                    out,
                    |b: ByteArray| String::from_utf8_lossy(b.data()).into_owned(),
                    &e,
                )?,
            }
        }
        rows += n;
    }
    Ok(Columns {
        names,
        values,
        rows,
    })
}

/// Reads `n` records of one column chunk into `out`, nulls as `None`.
fn read_col<T, U>(
    col: parquet::column::reader::ColumnReader,
    n: usize,
    optional: bool,
    out: &mut Vec<Option<U>>,
    conv: impl Fn(T::T) -> U,
    e: &impl Fn(parquet::errors::ParquetError) -> Error,
) -> Result<()>
where
    T: parquet::data_type::DataType,
{
    let mut r = parquet::column::reader::get_typed_column_reader::<T>(col);
    let mut got = 0usize;
    while got < n {
        let mut vals: Vec<T::T> = Vec::new();
        let mut defs: Vec<i16> = Vec::new();
        let (recs, nv, _) = r
            .read_records(n - got, optional.then_some(&mut defs), None, &mut vals)
            .map_err(e)?;
        if recs == 0 {
            return Err(e(parquet::errors::ParquetError::General(format!(
                "column chunk ends after {got} of {n} rows"
            ))));
        }
        debug_assert_eq!(nv, vals.len());
        let mut it = vals.into_iter().map(&conv);
        if optional {
            for d in &defs[..recs] {
                out.push(if *d > 0 { it.next() } else { None });
            }
        } else {
            out.extend(it.map(Some));
        }
        got += recs;
    }
    Ok(())
}

/// Rows and rows with `converged = false` of a results file (CSV or Parquet).
pub fn count_rows(path: &Path) -> Result<(usize, usize)> {
    let t = read(path)?;
    let diverged = match t.get("converged") {
        Some(Values::Bool(v)) => v.iter().filter(|x| **x == Some(false)).count(),
        _ => 0,
    };
    Ok((t.rows, diverged))
}
