//! Running stages: step counts, early stop on the ratio, trimming, bonding, wall motion.

mod common;
use common::edit;
use tilth_scene::{build_world, parse, run_stage, sample_interval, SceneError, StageEnd, StageProgress};

/// A few spheres above the floor of a closed box, with a fixed timestep of 1e-4 s.
fn drop_scenario(stages: &str) -> String {
    let base = edit("count = 50", "count = 8\nmax = [\"0.1 m\", \"0.1 m\", \"0.03 m\"]").replace(
        "min = [\"0 m\", \"0 m\", \"0 m\"]\nmax = [\"0.1 m\", \"0.1 m\", \"0.1 m\"]\n",
        "min = [\"0 m\", \"0 m\", \"0.01 m\"]\n",
    );
    let at = base.find("[[stage]]").unwrap();
    format!("{}{}", &base[..at], stages)
}

#[test]
fn runs_the_planned_number_of_steps() {
    let s = parse(
        &drop_scenario(
            "[[stage]]\nname = \"fall\"\nduration = \"0.01 s\"\n\n[[stage]]\nname = \"more\"\nsteps = 37\n",
        ),
        "drop.toml",
    )
    .unwrap();
    let mut w = build_world(&s).unwrap();
    assert_eq!(w.spheres.len(), 8);
    let mut calls: Vec<StageProgress> = Vec::new();
    let r = run_stage(&mut w, &s, 0, &mut |p, _| calls.push(p.clone())).unwrap();
    assert_eq!(r.name, "fall");
    assert_eq!(r.steps, 100);
    assert!((r.sim_time - 0.01).abs() < 1e-12);
    assert!(!r.stopped_by_ratio);
    assert_eq!((r.bonds_installed, r.spheres_deleted), (0, 0));
    // ratio evaluated every 100 steps even without until_ratio_average
    assert!(r.ratio_average.is_some());
    // progress: at least every 200 steps (here every step: 100/200 < 1) and at the end
    assert!(calls.len() >= 100, "{}", calls.len());
    assert!(calls.windows(2).all(|p| p[1].steps >= p[0].steps));
    let last = calls.last().unwrap();
    assert_eq!((last.stage, last.stage_name.as_str(), last.steps), (0, "fall", 100));
    assert_eq!(last.stage_end, 0.01);
    // the spheres fell freely (centres started 1 cm above the floor)
    let z0 = 0.015;
    let fall = 0.5 * 9.81 * 0.3 * 0.01f64.powi(2); // local damping 0.7 leaves 0.3 g
    let z = w.spheres.position[0].z;
    assert!((z - (z0 - fall)).abs() < 2e-5, "z = {z}, expected about {}", z0 - fall);

    let r = run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap();
    assert_eq!(r.steps, 37);
    assert_eq!(w.steps, 137);
    assert!((r.sim_time - 0.0137).abs() < 1e-12);
    assert!((sample_interval(&s) - (0.01 + 37.0 * 1e-4) / 200.0).abs() < 1e-15);
}

#[test]
fn until_ratio_average_stops_early() {
    let s = parse(
        &drop_scenario("[[stage]]\nname = \"settle\"\nduration = \"2 s\"\nuntil_ratio_average = 1e-3\n"),
        "drop.toml",
    )
    .unwrap();
    let mut w = build_world(&s).unwrap();
    let r = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    assert!(r.stopped_by_ratio);
    assert!(r.steps < 20_000 && r.steps % 100 == 0, "{}", r.steps);
    assert!(r.ratio_average.unwrap() < 1e-3);
    // resting on the floor
    assert!(w.spheres.position.iter().all(|p| (p.z - 0.005).abs() < 1e-4), "{:?}", w.spheres.position);
}

#[test]
fn delete_above_trims_and_install_bonds_bonds() {
    // two layers of 3 × 3 touching spheres (spacing 10 mm = one diameter)
    let text = edit(
        "count = 50",
        "count = 18\nspacing = \"10 mm\"\nmax = [\"0.03 m\", \"0.03 m\", \"0.1 m\"]",
    )
    .replace("min = [\"0 m\", \"0 m\", \"0 m\"]\nmax = [\"0.1 m\", \"0.1 m\", \"0.1 m\"]\n", "min = [\"0 m\", \"0 m\", \"0 m\"]\n")
    .replace(
        "model = \"linear\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5",
        "model = \"linearpbond\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5\npb_kn = \"1e8 Pa/m\"\npb_ks = \"1e8 Pa/m\"\npb_ten = \"1e5 Pa\"\npb_coh = \"1e5 Pa\"",
    )
    .replace(
        "duration = \"0.01 s\"",
        "steps = 10\ndelete_above = \"10 mm\"\ninstall_bonds = { gap = \"0.5 mm\" }\nreset_linear_force = true",
    );
    let s = parse(&text, "bond.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    assert_eq!(w.spheres.len(), 18);
    let r = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    assert_eq!(r.spheres_deleted, 9, "the upper layer (z = 15 mm) goes");
    assert_eq!(w.spheres.len(), 9);
    // a 3 × 3 layer has 12 edge neighbours; diagonals are 4.1 mm apart
    assert_eq!(r.bonds_installed, 12);
    assert_eq!(w.bonds.len(), 12);
    assert_eq!(r.steps, 10);
}

#[test]
fn wall_velocity_moves_the_wall() {
    let text = drop_scenario(
        "[[stage]]\nname = \"still\"\nsteps = 10\n\n[[stage]]\nname = \"lift\"\nsteps = 50\n\
         wall_velocity = [{ wall = \"bin.xmax\", velocity = [\"0 m/s\", \"0 m/s\", \"0 m/s\"] }, \
         { wall = \"bin\", velocity = [\"2 mm/s\", \"0 m/s\", \"0 m/s\"] }]\n",
    );
    let s = parse(&text, "walls.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    assert!(w.walls.iter().all(|w| w.velocity == glam::DVec3::ZERO));
    run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap();
    // the later entry (whole box) wins over the earlier one (one plane)
    for wall in &w.walls {
        assert_eq!(wall.velocity, glam::DVec3::new(0.002, 0.0, 0.0), "{}", wall.name);
    }
    let tilth_engine::WallShape::Plane { point, .. } = w.walls[0].shape else { panic!() };
    assert!((point.x - 0.002 * 50.0 * 1e-4).abs() < 1e-12, "{point:?}");
}

#[test]
fn blow_up_keeps_the_engine_message() {
    let text = drop_scenario("[[stage]]\nname = \"fall\"\nduration = \"0.1 s\"\n")
        .replace("timestep = \"1e-4 s\"", "timestep = \"1e-4 s\"\nmax_speed = \"0.01 m/s\"");
    let s = parse(&text, "drop.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let e = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap_err();
    let SceneError::Engine { context, source } = &e else { panic!("engine error expected, got {e}") };
    assert_eq!(context, "drop.toml: stage 'fall' (1 of 1)");
    assert!(matches!(source, tilth_engine::EngineError::BlowUp(_)));
    let msg = e.to_string();
    assert!(msg.starts_with("drop.toml: stage 'fall' (1 of 1): simulation blew up at t = "), "{msg}");
    assert!(msg.ends_with(&source.to_string()));
}

#[test]
fn damping_changes_between_stages() {
    let text = drop_scenario(
        "[[stage]]\nname = \"damped\"\nsteps = 100\n\n[[stage]]\nname = \"free\"\nsteps = 100\n\
         damp = [{ material = \"soil\", damp = 0.0 }]\n",
    );
    let s = parse(&text, "damp.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let soil = w.materials.id("soil").unwrap();
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    assert_eq!(w.materials.get(soil).local_damping, 0.7);
    let v0 = w.spheres.velocity[0].z;
    run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap();
    assert_eq!(w.materials.get(soil).local_damping, 0.0);
    // undamped free fall over 100 steps of 1e-4 s: Δv = −g·0.01 s
    let dv = w.spheres.velocity[0].z - v0;
    assert!((dv + 9.81 * 0.01).abs() < 1e-9, "Δv = {dv}");
}

#[test]
fn progress_comes_at_every_sample_time() {
    let text = drop_scenario("[[stage]]\nname = \"fall\"\nsteps = 1000\n\n[output]\ninterval = \"2.5 ms\"\n");
    let s = parse(&text, "drop.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let mut times = Vec::new();
    run_stage(&mut w, &s, 0, &mut |p, world| {
        assert_eq!(p.sim_time, world.time);
        times.push(p.sim_time)
    })
    .unwrap();
    // every 5 steps (1000 / 200) and at each 2.5 ms: the samples are not missed
    for k in 1..=40 {
        let t = k as f64 * 2.5e-3;
        assert!(times.iter().any(|&x| x >= t - 1e-12 && x < t + 1e-4 - 1e-12), "no progress call at t = {t}");
    }
    assert!(times.len() >= 200 && times.len() <= 202, "{}", times.len());
}

#[test]
fn stage_index_out_of_range() {
    let s = parse(&drop_scenario("[[stage]]\nsteps = 1\n"), "x.toml").unwrap();
    assert_eq!(s.stages[0].name, "stage1");
    let mut w = build_world(&s).unwrap();
    let e = run_stage(&mut w, &s, 3, &mut |_, _| {}).unwrap_err().to_string();
    assert_eq!(e, "x.toml:1: stage: there is no stage 3: the scenario has 1 stage(s)");
}

/// The shipped blade scenario loads, builds and runs a few hundred steps of every stage.
#[test]
fn blade_block_runs_a_few_hundred_steps_per_stage() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/blade_block.toml");
    let mut s = tilth_scene::load(std::path::Path::new(path)).unwrap();
    assert_eq!(s.simulation.name, "blade_block");
    assert_eq!(s.stages.len(), 3);
    assert_eq!(sample_interval(&s), 1e-3);
    for st in &mut s.stages {
        st.end = StageEnd::Steps(300);
        st.until_ratio_average = None;
    }
    let mut w = build_world(&s).unwrap();
    assert_eq!(w.spheres.len(), 3000);
    assert_eq!(w.walls.len(), 6);
    let mut reports = Vec::new();
    for i in 0..s.stages.len() {
        reports.push(run_stage(&mut w, &s, i, &mut |_, _| {}).unwrap());
    }
    assert!(reports.iter().all(|r| r.steps == 300));
    assert!(reports[1].spheres_deleted > 0);
    assert!(w.spheres.position.iter().all(|p| p.z <= 0.075 + 0.01), "trimmed at 75 mm");
    let plate = &w.walls[w.wall_index("plate").unwrap()];
    assert_eq!(plate.velocity, glam::DVec3::new(1.0, 0.0, 0.0));
    let tilth_engine::WallShape::Rect { center, .. } = plate.shape else { panic!() };
    assert!(center.x > -0.01 + 300.0 * 1e-5, "the plate moved: {center:?}");
}

/// The shipped quickstart (disc through a coarse bonded bin) loads, builds, and its disc
/// rests while the soil settles and rolls forward in the cut stage.
#[test]
fn quickstart_disc_rests_then_rolls() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/quickstart.toml");
    let mut s = tilth_scene::load(std::path::Path::new(path)).unwrap();
    assert_eq!(s.simulation.name, "quickstart");
    assert_eq!(s.tools.len(), 1);
    for st in &mut s.stages {
        st.end = StageEnd::Steps(100);
        st.until_ratio_average = None;
    }
    let mut w = build_world(&s).unwrap();
    let disc = s.tools[0].wall_index;
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    assert_eq!(w.walls[disc].velocity, glam::DVec3::ZERO);
    run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap();
    run_stage(&mut w, &s, 2, &mut |_, _| {}).unwrap();
    assert!((w.walls[disc].velocity.x - 8.0 / 3.6).abs() < 1e-12);
    assert!((w.walls[disc].spin.length() - 8.0 / 3.6 / 0.254).abs() < 1e-9);
}

/// A stage keeps the pair forces only on the steps whose end it hands to `control` (the
/// reports, the sample times, the ratio checks and the last step), and on every one of
/// those: a probe never reads an older step's forces.
#[test]
fn the_world_handed_to_control_has_kept_its_pair_forces() {
    // 200 spheres that land in two layers; samples every 0.37 ms (3.7 steps), a stage
    // that ends by its duration between report steps
    let text = edit(
        "max = [\"0.1 m\", \"0.1 m\", \"0.1 m\"]\ncount = 50",
        "max = [\"0.1 m\", \"0.1 m\", \"0.06 m\"]\ncount = 200",
    )
    .replace("duration = \"0.01 s\"\n", "duration = \"0.2345 s\"\n\n[output]\ninterval = \"0.37 ms\"\n");
    let s = parse(&text, "drop.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let (mut calls, mut touching) = (0, 0);
    let r = run_stage(&mut w, &s, 0, &mut |_, world| {
        assert!(world.loads_kept(), "control at step {} sees older pair forces", world.steps);
        calls += 1;
        let mut n = 0;
        world.for_each_pair_force(|_, _, _| n += 1);
        touching += (n > 0) as usize;
    })
    .unwrap();
    assert!(w.loads_kept(), "the last step must keep its forces");
    assert_eq!(r.steps, 2345);
    assert!(calls > 600 && (calls as u64) < r.steps, "{calls} calls");
    assert!(touching > 100, "the spheres must touch for the forces to matter ({touching} calls)");
}
