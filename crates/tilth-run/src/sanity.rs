//! Physics sanity checks that need no stepping, run by `tilth check` and at the start of
//! every run: scenarios that cannot give a meaningful result are refused before any time
//! is spent (errors); doubtful ones are run but flagged on the terminal, in `log.txt` and
//! in `summary.json` (`warnings`).

use crate::error::{Result, RunError};
use tilth_engine::{MaterialId, WallShape, World};
use tilth_scene::{Scenario, StageEnd, TimestepDef};

/// One finding: what is wrong, named by the scenario key it concerns.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    pub error: bool,
    pub message: String,
}

/// Densities above this are no soil, residue or steel (osmium, the densest element, is
/// 22,590 kg/m³): most likely a unit slip.
const DENSITY_DOUBT: f64 = 25_000.0;
/// A tool this many times larger or smaller than the bin is most likely in other units.
const SIZE_DOUBT: f64 = 20.0;

/// Every finding for the world built from `sc` (before any step), errors first.
pub fn findings(sc: &Scenario, world: &World) -> Vec<Finding> {
    let (mut errors, mut warnings) = (Vec::new(), Vec::new());
    let mut error = |m: String| errors.push(m);
    let mut warn = |m: String| warnings.push(m);
    // residue and stalks are laid out by stages, so they count though absent at the start
    let later = !sc.residue.is_empty() || !sc.stalks.is_empty();
    if world.spheres.is_empty() && world.capsules.is_empty() && !later {
        error(
            "the scenario makes no spheres and no residue: there is nothing to simulate ([[spheres]])".into(),
        );
    }
    let dt = world.dt;
    for st in &sc.stages {
        if let StageEnd::Duration(d) = st.end {
            // an infinite Δt: nothing to bound it before the stages lay bodies out
            if dt.is_finite() && d < dt {
                error(format!(
                    "stage '{}' (line {}): duration {d:.3e} s is shorter than one timestep ({dt:.3e} s), \
                     so it would run no step",
                    st.name, st.line
                ));
            }
        }
    }
    missing_models(world, &layer_materials(sc), &mut error);
    if let TimestepDef::Fixed { dt } = sc.simulation.timestep {
        let stable = tilth_engine::motion::timestep::packed_timestep(&world.spheres, &world.materials, 1.0);
        if dt > stable {
            warn(format!(
                "simulation.timestep = {dt:.3e} s is {:.1}× the critical timestep of packed soil \
                 ({stable:.3e} s): the run will likely blow up; use at most that, or timestep = \"auto\"",
                dt / stable
            ));
        }
    }
    for m in 0..world.materials.len() {
        let mat = world.materials.get(m as MaterialId);
        if mat.density > DENSITY_DOUBT {
            warn(format!(
                "material '{}': density {:.3e} kg/m³ is above any real material (check the units)",
                mat.name, mat.density
            ));
        }
    }
    tool_doubts(sc, world, &mut error, &mut warn);
    let finding = |error| move |message| Finding { error, message };
    errors.into_iter().map(finding(true)).chain(warnings.into_iter().map(finding(false))).collect()
}

/// Materials that stages assign to spheres later (depth layers).
fn layer_materials(sc: &Scenario) -> Vec<MaterialId> {
    sc.stages.iter().flat_map(|s| s.layers.iter().map(|l| l.material_id)).collect()
}

/// Bodies whose materials can meet must have a contact model, and a linear model a
/// stiffness above zero (else they pass through each other).
fn missing_models(world: &World, later: &[MaterialId], error: &mut impl FnMut(String)) {
    let mut spheres: Vec<MaterialId> = world.spheres.material.clone();
    spheres.extend_from_slice(later);
    spheres.extend(world.capsules.material.iter().copied());
    spheres.sort_unstable();
    spheres.dedup();
    let mut walls: Vec<MaterialId> = world.walls.iter().map(|w| w.material).collect();
    walls.sort_unstable();
    walls.dedup();
    let mats = &world.materials;
    let name = |m: MaterialId| mats.get(m).name.clone();
    let mut check = |a: MaterialId, b: MaterialId| match mats.model_index(a, b) {
        None => error(format!(
            "no [[contact]] for materials [\"{}\", \"{}\"], which meet in this scenario: add one",
            name(a),
            name(b)
        )),
        Some(k) => {
            if let Some(p) = mats.model(k).linear() {
                let (kn, _) = p.stiffness_for(0.005, 0.005);
                if !(kn > 0.0) {
                    error(format!(
                        "[[contact]] materials [\"{}\", \"{}\"]: kn = 0, so the bodies pass through each other",
                        name(a),
                        name(b)
                    ));
                }
            }
        }
    };
    for (i, &a) in spheres.iter().enumerate() {
        for &b in &spheres[i..] {
            check(a, b);
        }
        for &w in &walls {
            check(a, w);
        }
    }
}

/// The highest upward-facing plane (the bin floor): its name and height.
fn floor_of(world: &World) -> Option<(String, f64)> {
    world
        .walls
        .iter()
        .filter_map(|w| match w.shape {
            WallShape::Plane { point, normal } if normal.z > 0.99 => Some((w.name.clone(), point.z)),
            _ => None,
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Tools below the floor (errors); far larger or smaller than the bin (a units slip),
/// above the trimmed soil, or at the same place as another (warnings).
fn tool_doubts(sc: &Scenario, world: &World, error: &mut impl FnMut(String), warn: &mut impl FnMut(String)) {
    let (lo, hi) = world.spheres.position.iter().fold(
        (tilth_engine::DVec3::splat(f64::INFINITY), tilth_engine::DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let soil = (hi - lo).length();
    for (i, t) in sc.tools.iter().enumerate() {
        if let Some((v, _)) = world.wall_triangles(t.wall_index) {
            let (a, b) = v.iter().fold((v[0], v[0]), |(a, b), &p| (a.min(p), b.max(p)));
            let size = (b - a).length();
            if soil.is_finite() && soil > 0.0 && (size > SIZE_DOUBT * soil || size * SIZE_DOUBT * 50.0 < soil)
            {
                warn(format!(
                    "tool '{}' is {size:.3e} m across and the soil {soil:.3e} m: check the mesh units \
                     (e.g. unit = \"mm\")",
                    t.name
                ));
            }
        }
        if let Some((v, _)) = world.wall_triangles(t.wall_index) {
            let lowest = v.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
            if let Some((floor, z)) = floor_of(world) {
                if lowest < z - 1e-9 {
                    error(format!(
                        "tool '{}' reaches {:.1} mm below the floor '{floor}' at the start: place it above the floor",
                        t.name,
                        (z - lowest) * 1e3
                    ));
                }
            }
            if let Some(top) = sc.stages.iter().filter_map(|s| s.delete_above).reduce(f64::min) {
                if lowest > top {
                    warn(format!(
                        "tool '{}' starts {:.1} mm above the trimmed soil surface (z = {top:.4} m): it cuts \
                         air unless a stage moves it down",
                        t.name,
                        (lowest - top) * 1e3
                    ));
                }
            }
        }
        for u in &sc.tools[..i] {
            if u.center == t.center && u.rotation == t.rotation {
                warn(format!("tools '{}' and '{}' are at the same pose", u.name, t.name));
            }
        }
    }
}

/// The errors among the findings as one [`RunError::Insane`]; else the warnings' texts.
pub fn refuse_errors(sc: &Scenario, world: &World) -> Result<Vec<String>> {
    let (errors, warnings): (Vec<Finding>, Vec<Finding>) =
        findings(sc, world).into_iter().partition(|f| f.error);
    if !errors.is_empty() {
        return Err(RunError::Insane {
            scenario: sc.source_path.clone(),
            problems: errors.into_iter().map(|f| f.message).collect(),
        });
    }
    Ok(warnings.into_iter().map(|f| f.message).collect())
}
