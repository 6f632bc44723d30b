//! Checkpoint files: a versioned container around the engine state and the run's place
//! in its scenario, with a checksum, written atomically (temporary file, sync, rename, folder sync).
//!
//! Layout: `TILTHCKP` · format version (u32) · header length (u64) · header (JSON) ·
//! state length (u64) · engine state · FNV-1a 64 checksum of everything before it.

use crate::error::{Result, RunError};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tilth_engine::hash::fnv1a64;
use tilth_measure::fsutil::write_atomic;

const MAGIC: &[u8; 8] = b"TILTHCKP";
const FORMAT: u32 = 1;

/// Where the run stood when the checkpoint was taken.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Header {
    pub tilth_version: String,
    /// The scenario file as it was run (a resume needs nothing else).
    pub scenario_text: String,
    pub scenario_path: String,
    /// Stage in progress and where it began.
    pub stage: usize,
    /// Whether that stage had begun (its actions done): a checkpoint at a stage boundary
    /// resumes by running the next stage from its start.
    pub stage_started: bool,
    pub stage_start_time: f64,
    pub stage_start_steps: u64,
    /// Simulated time of the next history sample.
    pub next_history_sample: f64,
    pub threads_note: String,
    /// Per tool, its load integrals at the last `forces.csv` row (where the next interval
    /// average starts).
    #[serde(default)]
    pub tool_marks: Vec<Option<tilth_measure::tool_forces::LoadMark>>,
}

/// Writes the checkpoint atomically: a crash leaves the previous checkpoint intact.
pub fn write(path: &Path, header: &Header, state: &[u8]) -> Result<()> {
    let head = serde_json::to_vec(header).expect("a header always serialises");
    let mut buf = Vec::with_capacity(head.len() + state.len() + 40);
    buf.extend_from_slice(MAGIC);
    buf.extend_from_slice(&FORMAT.to_le_bytes());
    buf.extend_from_slice(&(head.len() as u64).to_le_bytes());
    buf.extend_from_slice(&head);
    buf.extend_from_slice(&(state.len() as u64).to_le_bytes());
    buf.extend_from_slice(state);
    let sum = fnv1a64(&buf);
    buf.extend_from_slice(&sum.to_le_bytes());
    Ok(write_atomic(path, &buf)?)
}

/// Reads and verifies a checkpoint; damaged, truncated or foreign files are refused.
pub fn read(path: &Path) -> Result<(Header, Vec<u8>)> {
    let buf = std::fs::read(path)
        .map_err(|e| RunError::Checkpoint(format!("cannot read the checkpoint {}: {e}", path.display())))?;
    let name = path.display();
    let bail = |msg: String| Err(RunError::Checkpoint(msg));
    if buf.len() < 8 + 4 + 8 + 8 + 8 || &buf[..8] != MAGIC {
        return bail(format!(
            "{name} is not a tilth checkpoint (it does not start with the TILTHCKP signature)"
        ));
    }
    let format = u32::from_le_bytes(buf[8..12].try_into().unwrap());
    if format != FORMAT {
        return bail(format!("{name} is a checkpoint of format {format}; this tilth reads format {FORMAT}"));
    }
    let (body, tail) = buf.split_at(buf.len() - 8);
    if fnv1a64(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
        return bail(format!(
            "{name} is damaged (checksum mismatch): it was truncated or changed after it was written"
        ));
    }
    let mut at = 12;
    let mut take = |n: usize| -> Result<&[u8]> {
        let s = body
            .get(at..at + n)
            .ok_or_else(|| RunError::Checkpoint(format!("{name} is damaged (truncated)")))?;
        at += n;
        Ok(s)
    };
    let hl = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
    let header: Header = serde_json::from_slice(take(hl)?)
        .map_err(|e| RunError::Checkpoint(format!("{name} has an unreadable header: {e}")))?;
    let sl = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
    let state = take(sl)?.to_vec();
    Ok((header, state))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        Header {
            tilth_version: "0".into(),
            scenario_text: "[simulation]".into(),
            scenario_path: "x.toml".into(),
            stage: 1,
            stage_started: true,
            stage_start_time: 0.5,
            stage_start_steps: 10,
            next_history_sample: 0.51,
            threads_note: String::new(),
            tool_marks: Vec::new(),
        }
    }

    #[test]
    fn round_trip_and_refusals() {
        let dir = std::env::temp_dir().join(format!("tilth-ckp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.tcp");
        write(&p, &header(), &[1, 2, 3, 4]).unwrap();
        let (h, s) = read(&p).unwrap();
        assert_eq!(h, header());
        assert_eq!(s, vec![1, 2, 3, 4]);
        assert!(!p.with_extension("tcp.tmp").exists(), "temporary file left behind");
        // flip one byte of the state: checksum
        let mut bytes = std::fs::read(&p).unwrap();
        let n = bytes.len();
        bytes[n - 10] ^= 1;
        std::fs::write(&p, &bytes).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("damaged"), "{e}");
        // truncated
        std::fs::write(&p, &bytes[..n / 2]).unwrap();
        assert!(read(&p).unwrap_err().to_string().contains("damaged"));
        // foreign
        std::fs::write(&p, b"solid cube\nendsolid\n-----------------").unwrap();
        assert!(read(&p).unwrap_err().to_string().contains("not a tilth checkpoint"));
    }
}
