//! Fuzzing the checkpoint reader: a real checkpoint (the tiny drop, stopped mid-run),
//! damaged anywhere, is refused with an error value; and engine states damaged *inside*
//! their compressed body, then re-sealed with a valid checksum so that they reach the
//! decoder, are refused or restore into a world that steps without a panic.
//!
//! Cases per property: 150 by default (seconds, for CI); `TILTH_FUZZ_CASES=20000` for a
//! long run by hand (see docs/testing.md).

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tilth_engine::World;

fn config(default: u32) -> ProptestConfig {
    let cases = std::env::var("TILTH_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() }
}

const DROP: &str = include_str!("../../../studies/tiny/drop.toml");

/// The checkpoint of the tiny drop stopped at 0.03 s, written once per test process.
fn checkpoint() -> &'static PathBuf {
    static CK: OnceLock<PathBuf> = OnceLock::new();
    CK.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("tilth-run-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let sc = d.join("drop.toml");
        std::fs::write(&sc, DROP).unwrap();
        let opts = tilth_run::RunOptions {
            out: Some(d.join("run")),
            stop_at: Some(0.03),
            ..tilth_run::RunOptions::new(1)
        };
        tilth_run::run(tilth_run::Start::Scenario(sc), opts, &mut tilth_run::Silent).unwrap();
        d.join("run/checkpoint.tcp")
    })
}

fn world() -> World {
    let sc = tilth_scene::parse(DROP, "drop.toml").unwrap();
    let mut w = tilth_scene::build_world(&sc).unwrap();
    w.prepare().unwrap();
    w
}

/// The engine state's uncompressed body and its version word.
fn raw_state() -> &'static (Vec<u8>, [u8; 4]) {
    static RAW: OnceLock<(Vec<u8>, [u8; 4])> = OnceLock::new();
    RAW.get_or_init(|| {
        let (_, state) = tilth_run::checkpoint::read(checkpoint()).unwrap();
        let body = &state[20..];
        (zstd::bulk::decompress(body, 1 << 28).unwrap(), state[..4].try_into().unwrap())
    })
}

/// An engine state with a valid header and checksum around `raw` (see
/// tilth-engine/src/checkpoint.rs: version, checksum of the body, raw length, zstd body).
fn reseal(raw: &[u8], version: [u8; 4]) -> Vec<u8> {
    let body = zstd::bulk::compress(raw, 1).unwrap();
    let mut out = version.to_vec();
    out.extend_from_slice(&tilth_engine::hash::fnv1a64(&body).to_le_bytes());
    out.extend_from_slice(&(raw.len() as u64).to_le_bytes());
    out.extend_from_slice(&body);
    out
}

#[derive(Clone, Debug)]
enum Damage {
    Flip(usize, u8),
    Cut(usize),
    Insert(usize, Vec<u8>),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        4 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Damage::Flip(i, b)),
        1 => any::<usize>().prop_map(Damage::Cut),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..9)).prop_map(|(i, b)| Damage::Insert(i, b)),
    ]
}

fn apply(mut bytes: Vec<u8>, damages: &[Damage]) -> Vec<u8> {
    for d in damages {
        let n = bytes.len().max(1);
        match d {
            Damage::Flip(i, b) if !bytes.is_empty() => bytes[i % n] ^= b | 1,
            Damage::Flip(..) => {}
            Damage::Cut(i) => bytes.truncate(i % n),
            Damage::Insert(i, b) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
        }
    }
    bytes
}

fn scratch(k: u64) -> PathBuf {
    checkpoint().parent().unwrap().join(format!("damaged_{k}.tcp"))
}

fn names(e: &tilth_run::RunError, p: &Path) -> bool {
    e.to_string().contains(&p.display().to_string())
}

proptest! {
    #![proptest_config(config(150))]

    #[test]
    fn a_damaged_checkpoint_file_is_refused_naming_it(
        damages in proptest::collection::vec(damage(), 1..4),
        k in any::<u64>(),
    ) {
        let bytes = apply(std::fs::read(checkpoint()).unwrap(), &damages);
        let p = scratch(k);
        std::fs::write(&p, &bytes).unwrap();
        let r = tilth_run::checkpoint::read(&p);
        let _ = std::fs::remove_file(&p);
        if bytes != std::fs::read(checkpoint()).unwrap() {
            let e = r.expect_err("a damaged checkpoint must be refused");
            prop_assert!(names(&e, &p), "{e}");
        }
    }

    #[test]
    fn a_damaged_engine_state_is_refused_or_steps_without_panic(
        damages in proptest::collection::vec(damage(), 1..3),
    ) {
        let (raw, version) = raw_state();
        let bytes = reseal(&apply(raw.clone(), &damages), *version);
        let mut w = world();
        if w.restore_state(&bytes).is_ok() {
            // whatever got through must be a world the engine can step (or stop with an error)
            for _ in 0..20 {
                if w.step().is_err() {
                    break;
                }
            }
            let _ = w.state_hash();
        }
    }
}
