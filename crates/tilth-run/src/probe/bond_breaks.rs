//! `bond_breaks.csv`: every bond break of the run (time, place, mode, the two sphere ids),
//! written at the end from the engine's record.

use super::{At, Finished, Probe, Setup};
use crate::error::{io, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use tilth_engine::{Failure, World};

pub struct BondBreaks {
    path: PathBuf,
}

impl BondBreaks {
    pub fn new(s: &Setup) -> Self {
        Self { path: s.dir.join("bond_breaks.csv") }
    }

    fn write(&self, w: &World) -> std::io::Result<()> {
        let mut out = BufWriter::new(File::create(&self.path)?);
        writeln!(out, "time_s,x_m,y_m,z_m,mode,id1,id2")?;
        for b in &w.bond_breaks {
            let mode = match b.mode {
                Failure::Tension => "tension",
                Failure::Shear => "shear",
            };
            writeln!(
                out,
                "{:.9e},{:.6e},{:.6e},{:.6e},{mode},{},{}",
                b.time, b.position.x, b.position.y, b.position.z, b.ids.0, b.ids.1
            )?;
        }
        out.flush()
    }
}

impl Probe for BondBreaks {
    fn sample(&mut self, _: &At) -> Result<()> {
        Ok(())
    }

    fn finish(&mut self, w: &World) -> Result<Finished> {
        self.write(w).map_err(io(&self.path))?;
        Ok(Finished::default())
    }
}
