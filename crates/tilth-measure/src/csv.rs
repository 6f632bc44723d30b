//! A buffered CSV writer for columns of numbers, on the `csv` crate (quoting, parsing).
//!
//! Unlike the VTK and PNG writers it appends as it goes (a time history should survive a
//! run that dies), so the file under its final name grows row by row; call
//! [`CsvWriter::finish`] (or [`CsvWriter::flush`] at checkpoints) to be sure rows are on disk.

use std::fs::File;
use std::path::{Path, PathBuf};

use crate::MeasureError;

/// A `csv` writer as tilth writes every CSV file: comma-separated, `\n` line ends, fields
/// quoted only when they hold a comma, quote or line break.
pub fn writer<W: std::io::Write>(w: W) -> ::csv::Writer<W> {
    ::csv::WriterBuilder::new()
        .terminator(::csv::Terminator::Any(b'\n'))
        .buffer_capacity(1 << 16)
        .from_writer(w)
}

/// A number as [`CsvWriter`] writes it: `{:.9e}` (ten significant digits); non-finite
/// values as `NaN`, `inf`, `-inf`.
fn number(v: f64, text: &mut String) {
    use std::fmt::Write as _;
    text.clear();
    if v.is_finite() {
        let _ = write!(text, "{v:.9e}");
    } else {
        let _ = write!(text, "{v}");
    }
}

fn csv_error(path: &Path, e: ::csv::Error) -> MeasureError {
    match e.into_kind() {
        ::csv::ErrorKind::Io(e) => MeasureError::io(path, e),
        other => MeasureError::Invalid(format!("{}: {other:?}", path.display())),
    }
}

/// Writes a header line, then rows of `f64` as `{:.9e}` (ten significant digits; `NaN`,
/// `inf`, `-inf`), separated by commas, lines ended by `\n`.
#[derive(Debug)]
pub struct CsvWriter {
    path: PathBuf,
    w: ::csv::Writer<File>,
    columns: usize,
    rows: u64,
    fields: Vec<String>,
}

impl CsvWriter {
    /// Creates (or truncates) `path` and writes the header. Column names that hold a comma,
    /// quote or line break are quoted.
    pub fn create<S: AsRef<str>>(path: impl AsRef<Path>, header: &[S]) -> Result<Self, MeasureError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|e| MeasureError::io(&path, e))?;
        let mut w = writer(file);
        w.write_record(header.iter().map(|h| h.as_ref())).map_err(|e| csv_error(&path, e))?;
        Ok(CsvWriter { path, w, columns: header.len(), rows: 0, fields: vec![String::new(); header.len()] })
    }

    /// Opens an existing file to append rows (a resumed run). Its header must be exactly
    /// `header`; returns the writer and the rows already there, parsed.
    pub fn append<S: AsRef<str>>(
        path: impl AsRef<Path>,
        header: &[S],
    ) -> Result<(Self, Vec<Vec<f64>>), MeasureError> {
        let path = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&path).map_err(|e| MeasureError::io(&path, e))?;
        // a last line without its newline was cut short by a crash: drop it
        let complete = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
        let mut r = ::csv::ReaderBuilder::new().from_reader(complete.as_bytes());
        let same = r.headers().is_ok_and(|h| h.iter().eq(header.iter().map(|s| s.as_ref())));
        if !same {
            return Err(MeasureError::Invalid(format!(
                "{}: its header does not match this run's columns, so rows cannot be appended",
                path.display()
            )));
        }
        let mut rows = Vec::new();
        for (n, record) in r.records().enumerate() {
            let row: Option<Vec<f64>> =
                record.ok().and_then(|rec| rec.iter().map(|v| v.parse::<f64>().ok()).collect());
            match row {
                Some(row) if row.len() == header.len() => rows.push(row),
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
        std::fs::write(&path, complete).map_err(|e| MeasureError::io(&path, e))?;
        let file =
            std::fs::OpenOptions::new().append(true).open(&path).map_err(|e| MeasureError::io(&path, e))?;
        let n = rows.len() as u64;
        let fields = vec![String::new(); header.len()];
        Ok((CsvWriter { path, w: writer(file), columns: header.len(), rows: n, fields }, rows))
    }

    /// Writes one row; it must have one value per header column.
    pub fn row(&mut self, values: &[f64]) -> Result<(), MeasureError> {
        if values.len() != self.columns {
            return Err(MeasureError::RowLength {
                path: self.path.clone(),
                row: self.rows + 1,
                got: values.len(),
                expected: self.columns,
            });
        }
        for (f, &v) in self.fields.iter_mut().zip(values) {
            number(v, f);
        }
        self.w.write_record(&self.fields).map_err(|e| csv_error(&self.path, e))?;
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
