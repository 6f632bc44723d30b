//! Writes the thesis discs as binary STL files (for a look in any mesh viewer) and prints
//! their measured numbers: `cargo run --release -p tilth-geometry --example export_discs -- DIR`.

use tilth_geometry::measure::{concave_face_depth, measure_notches, rim_radius};
use tilth_geometry::{validate, write_stl_binary, ConcaveDisc, NotchedDisc, TriMesh};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&dir)?;
    let discs: [(&str, TriMesh); 4] = [
        ("plain_508.stl", ConcaveDisc::thesis_508().mesh()?),
        ("notched_508.stl", NotchedDisc::thesis_508().mesh()?),
        ("plain_460.stl", ConcaveDisc::harrow_460().mesh()?),
        ("notched_460.stl", NotchedDisc::harrow_460().mesh()?),
    ];
    for (name, mesh) in &discs {
        let report = validate(mesh)?;
        let notches = measure_notches(mesh, 1e-9);
        println!(
            "{name}: {} triangles, rim radius {:.3} mm, depth {:.3} mm, volume {:.4e} m³, closed {}, \
             {} notches{}",
            report.triangles,
            rim_radius(mesh) * 1e3,
            concave_face_depth(mesh) * 1e3,
            report.volume,
            report.closed,
            notches.len(),
            notches
                .first()
                .map(|n| format!(
                    " (chord {:.2} mm, depth {:.2} mm from the chord)",
                    n.chord * 1e3,
                    n.depth_from_chord * 1e3
                ))
                .unwrap_or_default()
        );
        write_stl_binary(dir.join(name), mesh)?;
    }
    Ok(())
}
