//! Runs a scenario file in full, printing each stage's report.
//! `cargo run --release -p tilth-scene --example run_quickstart [scenario.toml]`
fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "scenarios/quickstart.toml".to_string());
    let s = match tilth_scene::load(std::path::Path::new(&path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let mut world = tilth_scene::build_world(&s).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1);
    });
    println!("{} spheres, {} walls", world.spheres.len(), world.walls.len());
    let t = std::time::Instant::now();
    for i in 0..s.stages.len() {
        let mut last = 0.0;
        let r = tilth_scene::run_stage(&mut world, &s, i, &mut |p, _| {
            if p.stage_time - last > 0.02 {
                last = p.stage_time;
                eprintln!(
                    "  {} t = {:.3} s, {} steps, ratio {:?}",
                    p.stage_name, p.stage_time, p.steps, p.ratio_average
                );
            }
        });
        match r {
            Ok(r) => println!(
                "{r:?}  bonds intact {}  dt = {:.3e} s, wall time {:.1} s",
                world.bonds.intact(),
                world.dt,
                t.elapsed().as_secs_f64()
            ),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
    }
    let top = world.spheres.position.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    println!(
        "final: {} spheres, top z = {top:.4} m, bonds intact {} / {}",
        world.spheres.len(),
        world.bonds.intact(),
        world.bonds.len()
    );
    for w in &world.walls {
        println!("  wall {} force {:?}", w.name, w.force);
    }
}
