//! Helpers shared by the CLI tests: the binary under test and fresh scratch folders.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The `tilth` binary built for these tests.
pub fn tilth() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tilth"))
}

/// An empty folder under the system temp dir, unique to this test process and `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tilth-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
