//! Ground-truth tables: a CSV with a header of column names and one number per
//! field, such as pyshoe's `*_truth.csv`
//! (`Time (s),X (m),Y (m),Z (m),Still vicon,Still shoe,…`) or the simulator's
//! truth files. Every column is kept by its exact header name.
//!
//! Unlike sensor recordings, truth must be complete: a malformed row is an
//! error naming the file and the line, because silently dropping truth rows
//! would shift every metric computed against it.

use crate::csv::{split_fields, strip_terminator};
use std::io::BufRead;
use std::path::Path;

/// Error reading a truth table.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    /// The file could not be opened or read.
    #[error("{name}: {error}")]
    Io {
        /// The source.
        name: String,
        /// The I/O error.
        #[source]
        error: std::io::Error,
    },
    /// A line is malformed.
    #[error("{name}: line {line}: {reason}")]
    Line {
        /// The source.
        name: String,
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A required column is missing.
    #[error("{name}: no column {column:?} (columns: {found})")]
    MissingColumn {
        /// The source.
        name: String,
        /// The column asked for.
        column: String,
        /// The columns present.
        found: String,
    },
}

/// A truth table: named numeric columns of equal length.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthTable {
    /// Where it came from.
    pub source: String,
    /// Column names in file order.
    pub names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl TruthTable {
    /// Rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A column by exact name.
    pub fn column(&self, name: &str) -> Result<&[f64], TruthError> {
        self.names.iter().position(|n| n == name).map(|i| self.columns[i].as_slice()).ok_or_else(|| {
            TruthError::MissingColumn {
                name: self.source.clone(),
                column: name.to_string(),
                found: self.names.join(", "),
            }
        })
    }

    /// `Time (s)`.
    pub fn time(&self) -> Result<&[f64], TruthError> {
        self.column("Time (s)")
    }

    /// Positions from `X (m)`, `Y (m)`, `Z (m)`.
    pub fn positions(&self) -> Result<Vec<[f64; 3]>, TruthError> {
        let (x, y, z) = (self.column("X (m)")?, self.column("Y (m)")?, self.column("Z (m)")?);
        Ok(x.iter().zip(y).zip(z).map(|((a, b), c)| [*a, *b, *c]).collect())
    }
}

/// Read a truth table from any reader.
pub fn read_truth<R: BufRead>(reader: R, name: &str) -> Result<TruthTable, TruthError> {
    let mut rows = TruthRows::new(reader, name)?;
    let names = rows.names().to_vec();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    while let Some(row) = rows.next_row()? {
        for (c, v) in columns.iter_mut().zip(row) {
            c.push(*v);
        }
    }
    Ok(TruthTable { source: name.to_string(), names, columns })
}

/// A truth table read row by row (constant memory): the header, then one row
/// of numbers at a time, checked as [`read_truth`] checks them.
#[derive(Debug)]
pub struct TruthRows<R> {
    lines: std::io::Lines<R>,
    name: String,
    names: Vec<String>,
    line_no: u64,
    row: Vec<f64>,
    rows: u64,
}

impl<R: BufRead> TruthRows<R> {
    /// Read the header (blank lines before it are skipped); a table without
    /// one is an error.
    pub fn new(reader: R, name: &str) -> Result<Self, TruthError> {
        let mut this = TruthRows {
            lines: reader.lines(),
            name: name.to_string(),
            names: Vec::new(),
            line_no: 0,
            row: Vec::new(),
            rows: 0,
        };
        match this.next_fields()? {
            Some(fields) => {
                this.names =
                    fields.iter().map(|f| f.trim().trim_start_matches('\u{feff}').to_string()).collect();
            }
            None => return Err(this.empty()),
        }
        Ok(this)
    }

    fn empty(&self) -> TruthError {
        TruthError::Line { name: self.name.clone(), line: 1, reason: "no header or no data row".into() }
    }

    fn bad(&self, reason: String) -> TruthError {
        TruthError::Line { name: self.name.clone(), line: self.line_no, reason }
    }

    /// The fields of the next non-blank line.
    fn next_fields(&mut self) -> Result<Option<Vec<String>>, TruthError> {
        for line in self.lines.by_ref() {
            self.line_no += 1;
            let line = line.map_err(|error| TruthError::Io { name: self.name.clone(), error })?;
            let text = strip_terminator(&line);
            if text.trim().is_empty() {
                continue;
            }
            let fields = split_fields(text)
                .ok_or_else(|| TruthError::Line {
                    name: self.name.clone(),
                    line: self.line_no,
                    reason: "unbalanced quotes".into(),
                })?
                .iter()
                .map(|f| f.to_string())
                .collect();
            return Ok(Some(fields));
        }
        Ok(None)
    }

    /// Column names in file order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The index of a column by exact name.
    pub fn index(&self, column: &str) -> Result<usize, TruthError> {
        self.names.iter().position(|n| n == column).ok_or_else(|| TruthError::MissingColumn {
            name: self.name.clone(),
            column: column.to_string(),
            found: self.names.join(", "),
        })
    }

    /// The next row, one number per column; `None` at the end (an error
    /// when there was no row at all).
    pub fn next_row(&mut self) -> Result<Option<&[f64]>, TruthError> {
        let Some(fields) = self.next_fields()? else {
            return if self.rows == 0 { Err(self.empty()) } else { Ok(None) };
        };
        if fields.len() != self.names.len() {
            return Err(self.bad(format!("{} fields, header has {}", fields.len(), self.names.len())));
        }
        self.row.clear();
        for (i, f) in fields.iter().enumerate() {
            let v: f64 = f
                .trim()
                .parse()
                .map_err(|_| self.bad(format!("column {:?}: not a number: {f:?}", self.names[i])))?;
            if !v.is_finite() {
                return Err(self.bad(format!("column {:?}: not finite: {f:?}", self.names[i])));
            }
            self.row.push(v);
        }
        self.rows += 1;
        Ok(Some(&self.row))
    }
}

/// Open a truth file as [`TruthRows`].
pub fn open_truth_file(path: &Path) -> Result<TruthRows<std::io::BufReader<std::fs::File>>, TruthError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|error| TruthError::Io { name: name.clone(), error })?;
    TruthRows::new(std::io::BufReader::new(file), &name)
}

/// Read a truth file.
pub fn read_truth_file(path: &Path) -> Result<TruthTable, TruthError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|error| TruthError::Io { name: name.clone(), error })?;
    read_truth(std::io::BufReader::new(file), &name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_columns_by_name() {
        let t = read_truth(
            "Time (s),X (m),Y (m),Z (m),Still vicon\n0,1,2,3,1\n0.005,1.5,2,3,0\n".as_bytes(),
            "t.csv",
        )
        .unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.time().unwrap(), &[0.0, 0.005]);
        assert_eq!(t.column("Still vicon").unwrap(), &[1.0, 0.0]);
        assert_eq!(t.positions().unwrap()[1], [1.5, 2.0, 3.0]);
        let e = t.column("Still foo").unwrap_err().to_string();
        assert!(e.contains("t.csv") && e.contains("Still foo") && e.contains("Still vicon"), "{e}");
    }

    #[test]
    fn malformed_rows_name_file_and_line() {
        let e = read_truth("Time (s),X (m)\n0,1\n0.1,x\n".as_bytes(), "t.csv").unwrap_err().to_string();
        assert!(e.starts_with("t.csv: line 3:"), "{e}");
        let e = read_truth("Time (s),X (m)\n0,1,2\n".as_bytes(), "t.csv").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("3 fields"), "{e}");
        assert!(read_truth("Time (s)\n".as_bytes(), "t.csv").is_err());
        let e = read_truth_file(Path::new("/nonexistent/t.csv")).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/t.csv"));
    }
}
