//! Atomic whole-file writes: write beside the target, then rename over it.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::MeasureError;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A temporary path in the same folder as `path` (so the rename stays on one file system),
/// unique to this process and call, ending in `.{ext}` when `ext` is given (the PNG encoder
/// picks its format from the extension).
pub(crate) fn temp_path(path: &Path, ext: Option<&str>) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp = format!(".{name}.{}.{n}.tmp", std::process::id());
    if let Some(ext) = ext {
        tmp.push('.');
        tmp.push_str(ext);
    }
    path.with_file_name(tmp)
}

/// Renames `tmp` over `path`; removes `tmp` if that fails.
pub(crate) fn commit(tmp: &Path, path: &Path) -> Result<(), MeasureError> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        MeasureError::io(path, e)
    })
}

/// Writes a whole file atomically: `fill` writes into a buffered temporary file, which is
/// flushed (and with `sync`, synced to disk) and renamed over `path`. On any error the
/// temporary file is removed and `path` is left as it was.
pub(crate) fn write_atomic(
    path: &Path,
    sync: bool,
    fill: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), MeasureError> {
    let tmp = temp_path(path, None);
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        fill(&mut w)?;
        w.flush()?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        if sync {
            file.sync_all()?;
        }
        Ok(())
    })();
    match result {
        Ok(()) => commit(&tmp, path),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(MeasureError::io(path, e))
        }
    }
}
