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

    /// Opens an existing file to append rows (a resumed run). Its header must be exactly
    /// `header`; returns the writer and the rows already there, parsed.
    pub fn append<S: AsRef<str>>(
        path: impl AsRef<Path>,
        header: &[S],
    ) -> Result<(Self, Vec<Vec<f64>>), MeasureError> {
        let path = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&path).map_err(|e| MeasureError::io(&path, e))?;
        let mut expected = String::new();
        for (i, h) in header.iter().enumerate() {
            if i > 0 {
                expected.push(',');
            }
            push_field(&mut expected, h.as_ref());
        }
        let mut lines = text.lines();
        if lines.next() != Some(expected.as_str()) {
            return Err(MeasureError::Invalid(format!(
                "{}: its header does not match this run's columns, so rows cannot be appended",
                path.display()
            )));
        }
        // a last line without its newline was cut short by a crash: drop it
        let complete: Vec<&str> = lines.collect();
        let complete =
            if text.ends_with('\n') { &complete[..] } else { &complete[..complete.len().saturating_sub(1)] };
        let mut rows = Vec::new();
        for (n, l) in complete.iter().enumerate() {
            let row: Result<Vec<f64>, _> = l.split(',').map(|v| v.parse::<f64>()).collect();
            match row {
                Ok(r) if r.len() == header.len() => rows.push(r),
                _ => {
                    return Err(MeasureError::Invalid(format!(
                        "{}: row {} is unreadable",
                        path.display(),
                        n + 1
                    )));
                }
            }
        }
        // rewrite without any torn last line, then append
        let mut keep = String::with_capacity(text.len());
        keep.push_str(&expected);
        keep.push('\n');
        for l in text.lines().skip(1).take(rows.len()) {
            keep.push_str(l);
            keep.push('\n');
        }
        std::fs::write(&path, keep).map_err(|e| MeasureError::io(&path, e))?;
        let file =
            std::fs::OpenOptions::new().append(true).open(&path).map_err(|e| MeasureError::io(&path, e))?;
        let w = BufWriter::with_capacity(1 << 16, file);
        let n = rows.len() as u64;
        Ok((CsvWriter { path, w, columns: header.len(), rows: n, line: String::new() }, rows))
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

#[cfg(test)]
mod resume_tests {
    use super::*;

    #[test]
    fn append_keeps_rows_and_drops_a_torn_last_line() {
        let dir = std::env::temp_dir().join(format!("tilth-csv-append-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("f.csv");
        let mut w = CsvWriter::create(&p, &["t", "f"]).unwrap();
        w.row(&[1.0, 2.0]).unwrap();
        w.row(&[2.0, 4.0]).unwrap();
        w.finish().unwrap();
        // a crash mid-row
        let mut text = std::fs::read_to_string(&p).unwrap();
        text.push_str("3.0e0,6");
        std::fs::write(&p, text).unwrap();
        let (mut w, rows) = CsvWriter::append(&p, &["t", "f"]).unwrap();
        assert_eq!(rows, vec![vec![1.0, 2.0], vec![2.0, 4.0]]);
        assert_eq!(w.rows(), 2);
        w.row(&[3.0, 6.0]).unwrap();
        w.finish().unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 4, "{text}");
        assert!(text.ends_with("3.000000000e0,6.000000000e0\n"), "{text}");
        assert!(CsvWriter::append(&p, &["t", "g"]).is_err(), "header mismatch must be refused");
    }
}
