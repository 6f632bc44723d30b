//! `--stop-before STAGE`: the run stops when the stage is about to begin, with the
//! stage-boundary checkpoint, and continues from it to the state of an uninterrupted run.

use std::path::PathBuf;
use tilth_run::{run, Outcome, RunOptions, Silent, Start};

/// The tiny drop with its one stage split in two ("drop", then "rest").
fn scenario(dir: &str) -> (PathBuf, PathBuf) {
    let d = std::env::temp_dir().join(format!("tilth-stop-before-{}-{dir}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let text = include_str!("../../../studies/tiny/drop.toml").replace(
        "duration = \"0.25 s\"",
        "duration = \"0.02 s\"\n\n[[stage]]\nname = \"rest\"\nduration = \"0.01 s\"",
    );
    let sc = d.join("drop.toml");
    std::fs::write(&sc, text).unwrap();
    (sc, d)
}

fn hash(o: &Outcome) -> String {
    match o {
        Outcome::Finished { summary, .. } => summary.state_hash.clone(),
        Outcome::Stopped { .. } => panic!("stopped"),
    }
}

#[test]
fn a_run_stopped_before_a_stage_continues_to_the_uninterrupted_state() {
    let (sc, d) = scenario("split");
    let whole = run(
        Start::Scenario(sc.clone()),
        RunOptions { out: Some(d.join("whole")), ..RunOptions::new(1) },
        &mut Silent,
    )
    .unwrap();
    let opts = |out: &str, before: Option<&str>| RunOptions {
        out: Some(d.join(out)),
        stop_before: before.map(str::to_string),
        ..RunOptions::new(1)
    };
    let stopped = run(Start::Scenario(sc.clone()), opts("part", Some("rest")), &mut Silent).unwrap();
    let Outcome::Stopped { checkpoint, .. } = stopped else { panic!("did not stop") };
    let (h, _) = tilth_run::checkpoint::read(&checkpoint).unwrap();
    assert_eq!((h.stage, h.stage_started), (1, false), "at the boundary to 'rest'");
    assert!((h.stage_start_time - 0.02).abs() < 1e-4, "{}", h.stage_start_time);
    let log = std::fs::read_to_string(d.join("part/log.txt")).unwrap();
    assert!(log.contains("stopped before stage 'rest'") && log.contains("tilth run --resume"), "{log}");
    // asked again from that checkpoint, the stage has begun there: refused
    let e = run(Start::Resume(checkpoint.clone()), opts("again", Some("drop")), &mut Silent).unwrap_err();
    assert!(e.to_string().contains("--stop-before drop: that stage has already begun"), "{e}");
    let done = run(Start::Resume(checkpoint), opts("rest", None), &mut Silent).unwrap();
    assert_eq!(hash(&done), hash(&whole));
    // an unknown stage is named with the ones there are
    let e = run(Start::Scenario(sc), opts("bad", Some("settle")), &mut Silent).unwrap_err();
    assert!(e.to_string().contains("--stop-before settle: no such stage (stages: drop, rest)"), "{e}");
}
