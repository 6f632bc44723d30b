//! Shared set-ups for the analytic tests (numbers from PHYSICS.md).
#![allow(dead_code)]

use tilth_engine::*;

pub const R: f64 = 5e-3;
pub const RHO: f64 = 2650.0;
/// Mass of the 5 mm test sphere, 1.38754e-3 kg.
pub fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// One material "ball" (and "wall"), with `model` for ball–ball and `wall_model` for
/// ball–wall contacts.
pub fn table(
    damp: f64,
    model: ContactModel,
    wall_model: ContactModel,
) -> (MaterialTable, MaterialId, MaterialId) {
    let mut t = MaterialTable::new();
    let b = t.add_material(Material { name: "ball".into(), density: RHO, local_damping: damp }).unwrap();
    let w = t.add_material(Material { name: "wall".into(), density: 0.0, local_damping: 0.0 }).unwrap();
    t.set_model(b, b, model);
    t.set_model(b, w, wall_model);
    (t, b, w)
}

pub fn linear(p: LinearParams) -> ContactModel {
    ContactModel { linear: p, bond: None }
}

pub fn settings(gravity: DVec3, dt: f64) -> Settings {
    Settings { gravity, timestep: Timestep::Fixed(dt), ..Settings::default() }
}

pub fn floor() -> WallShape {
    WallShape::Plane { point: DVec3::ZERO, normal: DVec3::Z }
}
