//! VTK frames for ParaView (`frames.pvd` + `vtk/`) every `[output] frame_interval`; with
//! stalks the spheres carry a `stalk` array (stalk index, −1 for other spheres).

use super::{At, Finished, Probe, Section, Setup};
use crate::error::Result;
use tilth_engine::World;
use tilth_measure::{DataArray, FrameWriter};
use tilth_scene::{Scenario, StageReport};

pub struct Frames {
    writer: FrameWriter,
    /// For the `stalk` array (stalk index per sphere, −1 for others) with `[[stalk]]` rows.
    stalks: Option<Scenario>,
}

fn extra(stalks: &Option<Scenario>, w: &World) -> Vec<DataArray> {
    match stalks {
        Some(sc) => vec![DataArray::ints("stalk", super::pictures::stalk_of_slots(w, sc))],
        None => Vec::new(),
    }
}

impl Frames {
    pub fn new(s: &Setup) -> Result<Self> {
        let interval = tilth_scene::frame_interval(s.sc);
        let writer = match s.resumed {
            Some(_) => FrameWriter::resume(s.dir, interval)?,
            None => FrameWriter::create(s.dir, interval)?,
        };
        Ok(Self { writer, stalks: (!s.sc.stalks.is_empty()).then(|| s.sc.clone()) })
    }
}

impl Probe for Frames {
    fn sample(&mut self, at: &At) -> Result<()> {
        let stalks = &self.stalks;
        self.writer.sample_with(at.world, false, || extra(stalks, at.world))?;
        Ok(())
    }

    fn stage_ends(&mut self, w: &World, _: usize, _: &StageReport) -> Result<()> {
        let stalks = &self.stalks;
        self.writer.sample_with(w, true, || extra(stalks, w))?;
        Ok(())
    }

    fn finish(&mut self, _: &World) -> Result<Finished> {
        Ok(Finished { section: Some(Section::VtkFrames(self.writer.frames())), lines: Vec::new() })
    }
}

#[cfg(test)]
mod tests {
    use super::super::pictures::tests::{scenario, scratch, world};
    use super::*;

    #[test]
    fn frames_of_a_stalk_scenario_carry_stalk_bond_state_and_speed() {
        let (sc, w) = world(&scenario(""));
        let dir = scratch("frames");
        let setup = Setup { sc: &sc, dir: &dir, world: &w, resumed: None };
        let mut f = Frames::new(&setup).unwrap();
        f.sample(&At { world: &w, stage: 1, stage_name: "lay", ratio: None, steps: 1 }).unwrap();
        let vtu = std::fs::read(dir.join("vtk/spheres_00000.vtu")).unwrap();
        let head = String::from_utf8_lossy(&vtu[..vtu.len().min(4000)]);
        for name in ["speed", "broken_bonds", "intact_bonds", "stalk", "id"] {
            assert!(head.contains(&format!("Name=\"{name}\"")), "{name} missing in {head}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
