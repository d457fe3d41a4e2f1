//! Table reading: a `results.csv` held column by column (numbers as `f64`, text
//! dictionary-coded), so that maps of million-row sweeps fit in memory.

use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One column of a [`ResultsTable`].
#[derive(Debug, Clone)]
enum ColumnData {
    /// Every non-empty cell parses as a number; empty cells are NaN.
    Num(Vec<f64>),
    /// Text cells, dictionary-coded.
    Text { dict: Vec<String>, codes: Vec<u32> },
}

/// One column of a [`ResultsTable`], borrowed.
#[derive(Debug, Clone, Copy)]
pub enum ColumnView<'a> {
    /// Numbers, one per row (empty cells NaN); the CSV cell is their shortest round-trip
    /// decimal (`format!("{v}")`).
    Num(&'a [f64]),
    /// Text: the distinct values, and each row's index into them.
    Text {
        /// The distinct values.
        dict: &'a [String],
        /// One index per row.
        codes: &'a [u32],
    },
}

/// A `results.csv` held column by column (numbers as `f64`, text dictionary-coded), so that maps of
/// million-row sweeps fit in memory.
#[derive(Debug, Clone)]
pub struct ResultsTable {
    names: Vec<String>,
    cols: Vec<ColumnData>,
    rows: usize,
    source: PathBuf,
}

impl ResultsTable {
    /// Reads `path` (header row of column names, one row per grid point): a results.csv, or
    /// a results.parquet (recognised by its magic bytes), which reads to the same table.
    pub fn read(path: &Path) -> Result<Self> {
        if crate::sweep::parquet::is_parquet(path) {
            return Self::from_parquet(path);
        }
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        Self::from_reader(std::io::BufReader::new(file), path)
    }

    /// Parses CSV text from `reader`; `source` names it in errors.
    pub fn from_reader(reader: impl std::io::Read, source: &Path) -> Result<Self> {
        let perr = |m: String| Error::Parse {
            path: source.to_path_buf(),
            message: m,
        };
        let mut rd = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(reader);
        let names: Vec<String> = rd
            .headers()
            .map_err(|e| perr(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        if names.is_empty() || names.iter().all(String::is_empty) {
            return Err(perr("no header row".into()));
        }
        let mut builders: Vec<ColBuilder> = names.iter().map(|_| ColBuilder::default()).collect();
        let mut rec = csv::StringRecord::new();
        let mut rows = 0usize;
        while rd.read_record(&mut rec).map_err(|e| perr(e.to_string()))? {
            for (b, cell) in builders.iter_mut().zip(rec.iter()) {
                b.push(cell);
            }
            rows += 1;
        }
        Ok(ResultsTable {
            names,
            cols: builders.into_iter().map(ColBuilder::finish).collect(),
            rows,
            source: source.to_path_buf(),
        })
    }

    /// Reads a results.parquet: numeric columns directly (nulls as NaN, as an empty CSV cell),
    /// the others through their CSV cell text, so the table equals the CSV's.
    fn from_parquet(path: &Path) -> Result<Self> {
        use crate::sweep::parquet::Values;
        let t = crate::sweep::parquet::read(path)?;
        let cols = t
            .values
            .iter()
            .map(|v| match v {
                Values::F64(x) => {
                    ColumnData::Num(x.iter().map(|x| x.unwrap_or(f64::NAN)).collect())
                }
                Values::I64(x) => {
                    ColumnData::Num(x.iter().map(|x| x.map_or(f64::NAN, |i| i as f64)).collect())
                }
                other => {
                    let mut b = ColBuilder::default();
                    for i in 0..other.len() {
                        b.push(&other.csv_cell(i));
                    }
                    b.finish()
                }
            })
            .collect();
        Ok(ResultsTable {
            names: t.names,
            cols,
            rows: t.rows,
            source: path.to_path_buf(),
        })
    }

    /// Column `col` as stored: numbers (empty cells NaN), or text as a dictionary and one code
    /// per row.
    pub fn column(&self, col: usize) -> ColumnView<'_> {
        match &self.cols[col] {
            ColumnData::Num(v) => ColumnView::Num(v),
            ColumnData::Text { dict, codes } => ColumnView::Text { dict, codes },
        }
    }

    /// The column names in file order.
    pub fn columns(&self) -> &[String] {
        &self.names
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// True when there are no data rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// The file the table was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// The index of the column `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The index of the column `name`, or an input error naming `field` and the columns there are.
    pub(super) fn require(&self, field: &str, name: &str) -> Result<usize> {
        self.index(name).ok_or_else(|| {
            Error::input(
                field,
                name,
                format!(
                    "no such column in {}; available columns: {}",
                    self.source.display(),
                    self.names.join(", ")
                ),
            )
        })
    }

    /// The name of column `col`.
    pub(crate) fn name(&self, col: usize) -> &str {
        &self.names[col]
    }

    /// The number at (`col`, `row`) (NaN for an empty cell), or `None` for a text column.
    pub fn num(&self, col: usize, row: usize) -> Option<f64> {
        match &self.cols[col] {
            ColumnData::Num(v) => Some(v[row]),
            ColumnData::Text { .. } => None,
        }
    }

    /// The cell as text (numbers as `fmt_num` writes them).
    pub fn text(&self, col: usize, row: usize) -> String {
        match &self.cols[col] {
            ColumnData::Num(v) => fmt_num(v[row]),
            ColumnData::Text { dict, codes } => dict[codes[row] as usize].clone(),
        }
    }

    /// Whether column `col` holds numbers (every non-empty cell parses as one).
    pub fn is_numeric(&self, col: usize) -> bool {
        matches!(self.cols[col], ColumnData::Num(_))
    }

    /// Whether two rows hold the same value in `col` (numbers exactly, two empty cells alike):
    /// values the sweep keeps apart are never the same.
    pub(super) fn same(&self, col: usize, a: usize, b: usize) -> bool {
        match &self.cols[col] {
            ColumnData::Num(v) => (v[a].is_nan() && v[b].is_nan()) || v[a] == v[b],
            ColumnData::Text { codes, .. } => codes[a] == codes[b],
        }
    }

    /// Distinct finite numbers of numeric column `col` over `rows`, sorted; `None` for text.
    pub(super) fn distinct_nums(
        &self,
        col: usize,
        rows: impl Iterator<Item = usize>,
    ) -> Option<Vec<f64>> {
        match &self.cols[col] {
            ColumnData::Num(v) => Some(distinct_values(rows.map(|r| v[r]))),
            ColumnData::Text { .. } => None,
        }
    }

    /// Distinct values of `col` over `rows`, as text, sorted (numerically for numbers).
    pub(crate) fn distinct(&self, col: usize, rows: impl Iterator<Item = usize>) -> Vec<String> {
        match &self.cols[col] {
            ColumnData::Num(v) => distinct_values(rows.map(|r| v[r]))
                .into_iter()
                .map(fmt_num)
                .collect(),
            ColumnData::Text { dict, codes } => {
                let mut seen = vec![false; dict.len()];
                for r in rows {
                    seen[codes[r] as usize] = true;
                }
                let mut out: Vec<String> = dict
                    .iter()
                    .zip(seen)
                    .filter(|(_, s)| *s)
                    .map(|(d, _)| d.clone())
                    .collect();
                out.sort();
                out
            }
        }
    }
}

/// Accumulates one column while reading: numeric until a cell fails to parse.
#[derive(Default)]
struct ColBuilder {
    nums: Vec<f64>,
    text: Option<TextBuilder>,
}

/// A dictionary-coded text column being read.
#[derive(Default)]
struct TextBuilder {
    dict: Vec<String>,
    index: HashMap<String, u32>,
    codes: Vec<u32>,
}

impl TextBuilder {
    fn push(&mut self, s: String) {
        let code = match self.index.get(&s) {
            Some(&c) => c,
            None => {
                let c = self.dict.len() as u32;
                self.index.insert(s.clone(), c);
                self.dict.push(s);
                c
            }
        };
        self.codes.push(code);
    }
}

impl ColBuilder {
    fn push(&mut self, cell: &str) {
        if self.text.is_none() {
            if cell.is_empty() {
                self.nums.push(f64::NAN);
                return;
            }
            if let Ok(v) = cell.parse::<f64>() {
                self.nums.push(v);
                return;
            }
            // Switch to text: re-encode what was read so far (NaN was an empty cell).
            let mut t = TextBuilder::default();
            for v in std::mem::take(&mut self.nums) {
                t.push(fmt_num(v));
            }
            self.text = Some(t);
        }
        self.text
            .as_mut()
            .expect("text column")
            .push(cell.to_string());
    }

    fn finish(self) -> ColumnData {
        match self.text {
            None => ColumnData::Num(self.nums),
            Some(t) => ColumnData::Text {
                dict: t.dict,
                codes: t.codes,
            },
        }
    }
}

/// Shortest text that reads back to the same number; empty for NaN.
pub(super) fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        format!("{v}")
    }
}

/// Sorted distinct finite values. Values are compared exactly: `results.csv` writes each number
/// in its shortest round-trip form, so two cells are one grid value exactly when the sweep wrote
/// the same number (`0.1` and `0.100000000001` stay two values).
pub(super) fn distinct_values(vals: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = vals.filter(|x| x.is_finite()).collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup_by(|a, b| a == b); // also merges -0 and +0
    v
}

/// Index of `v` in the sorted distinct `values` (exact match).
pub(super) fn find_value(values: &[f64], v: f64) -> Option<usize> {
    let i = values.partition_point(|&r| r < v);
    (i < values.len() && values[i] == v).then_some(i)
}

/// A value list for messages: at most 12 values, then the count.
pub(super) fn list_values(v: &[String]) -> String {
    const MAX: usize = 12;
    let shown: Vec<&str> = v
        .iter()
        .take(MAX)
        .map(|s| if s.is_empty() { "<empty>" } else { s.as_str() })
        .collect();
    let mut s = shown.join(", ");
    if v.len() > MAX {
        s.push_str(&format!(", … ({} values)", v.len()));
    }
    s
}
