//! A small buffered CSV writer for columns of numbers.
//!
//! Unlike the VTK and PNG writers it appends as it goes (a time history should survive a
//! run that dies), so the file under its final name grows row by row; call
//! [`CsvWriter::finish`] (or [`CsvWriter::flush`] at checkpoints) to be sure rows are on disk.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::MeasureError;

/// Writes a header line, then rows of `f64` as `{:.9e}` (ten significant digits), separated
/// by commas, lines ended by `\n`. Non-finite values are written `NaN`, `inf`, `-inf`.
#[derive(Debug)]
pub struct CsvWriter {
    path: PathBuf,
    w: BufWriter<File>,
    columns: usize,
    rows: u64,
    line: String,
}

impl CsvWriter {
    /// Creates (or truncates) `path` and writes the header. Column names that hold a comma,
    /// quote or line break are quoted.
    pub fn create<S: AsRef<str>>(path: impl AsRef<Path>, header: &[S]) -> Result<Self, MeasureError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|e| MeasureError::io(&path, e))?;
        let mut w = BufWriter::with_capacity(1 << 16, file);
        let mut line = String::new();
        for (i, h) in header.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            push_field(&mut line, h.as_ref());
        }
        line.push('\n');
        w.write_all(line.as_bytes()).map_err(|e| MeasureError::io(&path, e))?;
        line.clear();
        Ok(CsvWriter { path, w, columns: header.len(), rows: 0, line })
    }

    /// Writes one row; it must have one value per header column.
    pub fn row(&mut self, values: &[f64]) -> Result<(), MeasureError> {
        use std::fmt::Write as _;
        if values.len() != self.columns {
            return Err(MeasureError::RowLength {
                path: self.path.clone(),
                row: self.rows + 1,
                got: values.len(),
                expected: self.columns,
            });
        }
        self.line.clear();
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            if v.is_finite() {
                let _ = write!(self.line, "{v:.9e}");
            } else {
                let _ = write!(self.line, "{v}");
            }
        }
        self.line.push('\n');
        self.w.write_all(self.line.as_bytes()).map_err(|e| MeasureError::io(&self.path, e))?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far (not counting the header).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Pushes buffered rows to the file.
    pub fn flush(&mut self) -> Result<(), MeasureError> {
        self.w.flush().map_err(|e| MeasureError::io(&self.path, e))
    }

    /// Flushes and closes the file, reporting any write error (dropping the writer flushes
    /// too, but silently).
    pub fn finish(mut self) -> Result<(), MeasureError> {
        self.flush()
    }
}

fn push_field(line: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        line.push('"');
        line.push_str(&s.replace('"', "\"\""));
        line.push('"');
    } else {
        line.push_str(s);
    }
}
