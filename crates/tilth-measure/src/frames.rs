//! VTK frames of a running world for ParaView: spheres (`.vtu`, with velocity, speed,
//! displacement, contact-force magnitude, material/layer, broken- and intact-bond counts,
//! id, and what the caller adds: the stalk id),
//! walls and tools (`.vtp`), residue capsules (`.vtu` points with axis, length, radius,
//! velocity for glyphs and arrows, and `.vtp` surfaces), and a `.pvd` collection so the
//! whole series opens at once (parts: 0 spheres, 1 walls, 2 capsule points, 3 capsule
//! surfaces).

use crate::{
    write_capsule_surfaces_vtp, write_capsules_vtu, write_mesh_vtp, write_particles_vtu, DataArray,
    MeasureError, Pvd,
};
use std::path::{Path, PathBuf};
use tilth_engine::World;

/// Writes frames every `interval` of simulated time into `dir` (e.g. `run/vtk`), and
/// `frames.pvd` beside it.
pub struct FrameWriter {
    dir: PathBuf,
    pvd: Pvd,
    interval: f64,
    next: f64,
    count: usize,
}

impl FrameWriter {
    pub fn create(run_dir: impl AsRef<Path>, interval: f64) -> Result<Self, MeasureError> {
        let dir = run_dir.as_ref().join("vtk");
        std::fs::create_dir_all(&dir).map_err(|e| MeasureError::io(&dir, e))?;
        if !(interval > 0.0) {
            return Err(MeasureError::Invalid(format!("frame interval must be positive, got {interval} s")));
        }
        Ok(Self {
            dir,
            pvd: Pvd::new(run_dir.as_ref().join("frames.pvd")),
            interval,
            next: f64::NEG_INFINITY,
            count: 0,
        })
    }

    /// Continues the series of a resumed run: the collection is read back and numbering
    /// goes on after its last frame.
    pub fn resume(run_dir: impl AsRef<Path>, interval: f64) -> Result<Self, MeasureError> {
        let mut f = Self::create(&run_dir, interval)?;
        f.pvd = Pvd::load(run_dir.as_ref().join("frames.pvd"))?;
        let spheres: Vec<_> = f.pvd.entries().iter().filter(|e| e.part == 0).collect();
        f.count = spheres.len();
        if let Some(last) = spheres.last() {
            f.next = crate::next_on_grid(last.time, interval);
        }
        Ok(f)
    }

    pub fn frames(&self) -> usize {
        self.count
    }

    /// Writes a frame if its time has come (or `force`).
    pub fn sample(&mut self, w: &World, force: bool) -> Result<bool, MeasureError> {
        self.sample_with(w, force, Vec::new)
    }

    /// [`FrameWriter::sample`] with further per-sphere arrays (one value per slot, such as
    /// the stalk id of each sphere), made only when a frame is written.
    pub fn sample_with(
        &mut self,
        w: &World,
        force: bool,
        extra: impl FnOnce() -> Vec<DataArray>,
    ) -> Result<bool, MeasureError> {
        if !force && w.time + 1e-12 * self.interval < self.next {
            return Ok(false);
        }
        self.next = crate::next_on_grid(w.time, self.interval);
        let k = self.count;
        let s = &w.spheres;
        let pts: Vec<[f64; 3]> = s.position.iter().map(|p| p.to_array()).collect();
        let disp: Vec<[f64; 3]> =
            s.position.iter().zip(&s.initial_position).map(|(p, q)| (*p - *q).to_array()).collect();
        let mut data = vec![
            DataArray::vectors_from_dvec3("velocity", &s.velocity),
            DataArray::scalars("speed", s.velocity.iter().map(|v| v.length()).collect()),
            DataArray::vectors("displacement", disp),
            DataArray::scalars("contact_force", w.contact_force_magnitudes()),
            DataArray::ints("material", s.material.iter().map(|&m| m as i32).collect()),
            DataArray::ints("broken_bonds", w.broken_bonds_per_sphere().iter().map(|&n| n as i32).collect()),
            DataArray::ints("intact_bonds", intact_bonds(w)),
            DataArray::ints("id", s.id.iter().map(|&i| i as i32).collect()),
        ];
        data.extend(extra());
        let name = format!("spheres_{k:05}.vtu");
        write_particles_vtu(self.dir.join(&name), &pts, &s.radius, &data)?;
        self.pvd.add(w.time, format!("vtk/{name}"), 0);
        // all finite walls in one polydata, each triangle tagged with its wall index
        let (mut verts, mut tris, mut tag) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..w.walls.len() {
            if let Some((v, t)) = w.wall_triangles(i) {
                let base = verts.len() as u32;
                verts.extend(v.iter().map(|p| p.to_array()));
                tris.extend(t.iter().map(|t| t.map(|x| x + base)));
                tag.extend(std::iter::repeat(i as i32).take(t.len()));
            }
        }
        if !tris.is_empty() {
            let name = format!("walls_{k:05}.vtp");
            write_mesh_vtp(self.dir.join(&name), &verts, &tris, &[DataArray::ints("wall", tag)])?;
            self.pvd.add(w.time, format!("vtk/{name}"), 1);
        }
        let c = &w.capsules;
        if !c.is_empty() {
            let n = c.len();
            let centres: Vec<[f64; 3]> = c.position.iter().map(|p| p.to_array()).collect();
            let axes: Vec<[f64; 3]> = (0..n).map(|i| c.axis(i).to_array()).collect();
            let lengths: Vec<f64> = (0..n).map(|i| c.length(i)).collect();
            let disp: Vec<[f64; 3]> =
                c.position.iter().zip(&c.initial_position).map(|(p, q)| (*p - *q).to_array()).collect();
            let data = |with_vectors: bool| {
                let mut d = vec![
                    DataArray::ints("id", c.id.iter().map(|&i| i as i32).collect()),
                    DataArray::ints("tracer", c.tag.iter().map(|&t| t as i32).collect()),
                    DataArray::scalars("speed", c.velocity.iter().map(|v| v.length()).collect()),
                ];
                if with_vectors {
                    d.push(DataArray::vectors_from_dvec3("velocity", &c.velocity));
                    d.push(DataArray::vectors_from_dvec3("angular_velocity", &c.spin));
                    d.push(DataArray::vectors("displacement", disp.clone()));
                }
                d
            };
            let name = format!("residue_{k:05}.vtu");
            write_capsules_vtu(self.dir.join(&name), &centres, &axes, &lengths, &c.radius, &data(true))?;
            self.pvd.add(w.time, format!("vtk/{name}"), 2);
            let (p, q): (Vec<[f64; 3]>, Vec<[f64; 3]>) =
                (0..n).map(|i| c.ends(i)).map(|(a, b)| (a.to_array(), b.to_array())).unzip();
            let name = format!("residue_surface_{k:05}.vtp");
            write_capsule_surfaces_vtp(self.dir.join(&name), &p, &q, &c.radius, &data(false), 12)?;
            self.pvd.add(w.time, format!("vtk/{name}"), 3);
        }
        self.pvd.write()?;
        self.count += 1;
        Ok(true)
    }
}

/// Intact bonds each sphere takes part in (with `broken_bonds`, the bond state per particle).
fn intact_bonds(w: &World) -> Vec<i32> {
    let mut n = vec![0; w.spheres.len()];
    let b = &w.bonds;
    for k in 0..b.len() {
        if b.status[k] == tilth_engine::BondStatus::Bonded {
            n[b.end1[k] as usize] += 1;
            n[b.end2[k] as usize] += 1;
        }
    }
    n
}
