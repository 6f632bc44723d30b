//! VTK frames for ParaView (`frames.pvd` + `vtk/`) every `[output] frame_interval`.

use super::{At, Finished, Probe, Section, Setup};
use crate::error::Result;
use tilth_engine::World;
use tilth_measure::FrameWriter;
use tilth_scene::StageReport;

pub struct Frames {
    writer: FrameWriter,
}

impl Frames {
    pub fn new(s: &Setup) -> Result<Self> {
        let interval = tilth_scene::frame_interval(s.sc);
        let writer = match s.resumed {
            Some(_) => FrameWriter::resume(s.dir, interval)?,
            None => FrameWriter::create(s.dir, interval)?,
        };
        Ok(Self { writer })
    }
}

impl Probe for Frames {
    fn sample(&mut self, at: &At) -> Result<()> {
        self.writer.sample(at.world, false)?;
        Ok(())
    }

    fn stage_ends(&mut self, w: &World, _: usize, _: &StageReport) -> Result<()> {
        self.writer.sample(w, true)?;
        Ok(())
    }

    fn finish(&mut self, _: &World) -> Result<Finished> {
        Ok(Finished { section: Some(Section::VtkFrames(self.writer.frames())), lines: Vec::new() })
    }
}
