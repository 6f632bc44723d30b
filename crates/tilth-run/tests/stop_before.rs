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

/// `tilth run OTHER --from CHECKPOINT`: another scenario that differs only in the stages
/// from the checkpoint's on starts from it and ends in the state of its own uninterrupted
/// run; one that differs in what the earlier stages use is refused.
#[test]
fn another_scenario_starts_from_a_stage_boundary_checkpoint_only_when_the_earlier_stages_agree() {
    let (sc, d) = scenario("fork");
    let opts = |out: &str, before: Option<&str>| RunOptions {
        out: Some(d.join(out)),
        stop_before: before.map(str::to_string),
        ..RunOptions::new(1)
    };
    let Outcome::Stopped { checkpoint, .. } =
        run(Start::Scenario(sc.clone()), opts("part", Some("rest")), &mut Silent).unwrap()
    else {
        panic!("did not stop")
    };
    let base = std::fs::read_to_string(&sc).unwrap();
    let write = |name: &str, text: String| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    // the later stage longer and with other damping, the run renamed
    let other = write(
        "other.toml",
        base.replace(
            "duration = \"0.01 s\"",
            "duration = \"0.015 s\"\ndamp = [{ material = \"soil\", damp = 0.2 }]",
        )
        .replace("name = \"drop\"\nseed", "name = \"drop_other\"\nseed"),
    );
    let whole = run(Start::Scenario(other.clone()), opts("other_whole", None), &mut Silent).unwrap();
    let forked = run(
        Start::Fork { checkpoint: checkpoint.clone(), scenario: other.clone() },
        opts("other_forked", None),
        &mut Silent,
    )
    .unwrap();
    assert_eq!(hash(&forked), hash(&whole));
    assert_ne!(
        hash(&forked),
        hash(&run(Start::Resume(checkpoint.clone()), opts("same", None), &mut Silent).unwrap())
    );
    // the forked run's own checkpoints are its scenario's: cut off, it resumes to the same end
    let Outcome::Stopped { checkpoint: own, .. } = run(
        Start::Fork { checkpoint: checkpoint.clone(), scenario: other.clone() },
        RunOptions { stop_at: Some(0.025), ..opts("other_cut", None) },
        &mut Silent,
    )
    .unwrap() else {
        panic!("did not stop")
    };
    let (h, _) = tilth_run::checkpoint::read(&own).unwrap();
    assert!(h.scenario_text.contains("damp = 0.2") && h.stage_started);
    assert_eq!(hash(&run(Start::Resume(own), opts("other_cut", None), &mut Silent).unwrap()), hash(&whole));
    // a contact the first stage uses, or the first stage itself, differs: refused by name
    for (name, from, to) in
        [("stiff.toml", "kn = \"1e4 N/m\"", "kn = \"2e4 N/m\""), ("long.toml", "\"0.02 s\"", "\"0.03 s\"")]
    {
        assert!(base.contains(from));
        let p = write(name, base.replace(from, to));
        let e =
            run(Start::Fork { checkpoint: checkpoint.clone(), scenario: p }, opts(name, None), &mut Silent)
                .unwrap_err();
        assert!(e.to_string().contains("differ in what the stages before 'rest' (drop) depend on"), "{e}");
    }
    // a checkpoint inside a stage is no fork point
    let Outcome::Stopped { checkpoint: inside, .. } =
        run(Start::Scenario(sc), RunOptions { stop_at: Some(0.01), ..opts("inside", None) }, &mut Silent)
            .unwrap()
    else {
        panic!("did not stop")
    };
    let e =
        run(Start::Fork { checkpoint: inside, scenario: other }, opts("x", None), &mut Silent).unwrap_err();
    assert!(e.to_string().contains("inside stage 'drop'"), "{e}");
}
