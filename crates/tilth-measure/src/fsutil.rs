//! Atomic whole-file writes: write beside the target, then rename over it. The one
//! atomic write of tilth (outputs, study manifests and case files): readers — other
//! processes of a Slurm array or MPI job, a resumed run — never see half a file.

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

/// Syncs the folder holding `path`, so that a rename into it survives a power cut.
/// Folders that cannot be opened for syncing (some platforms) are left as they are.
fn sync_parent(path: &Path) -> Result<(), MeasureError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match File::open(dir) {
        Ok(d) => d.sync_all().map_err(|e| MeasureError::io(dir, e)),
        Err(_) => Ok(()),
    }
}

/// Writes `bytes` as the whole of `path`, durably: a temporary file beside it, synced,
/// renamed over `path`, then the folder synced. On any error the temporary file is removed
/// and `path` is left as it was. The folder must exist.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), MeasureError> {
    write_atomic_with(path.as_ref(), true, |w| w.write_all(bytes))
}

/// Writes a whole file atomically: `fill` writes into a buffered temporary file, which is
/// flushed and renamed over `path`. With `sync`, the file is synced before the rename and
/// the folder after it (frames written many times a run skip that cost: a lost frame is
/// rewritten by the resumed run).
pub(crate) fn write_atomic_with(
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
        Ok(()) => {
            commit(&tmp, path)?;
            if sync {
                sync_parent(path)?;
            }
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(MeasureError::io(path, e))
        }
    }
}
