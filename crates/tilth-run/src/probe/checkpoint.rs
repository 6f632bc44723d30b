//! When to checkpoint: every `[output] checkpoint_every` seconds of wall-clock time. The
//! run writes the file (after flushing every probe); stage boundaries and an interruption
//! checkpoint too, and reset the clock.

use super::{At, Finished, Probe, Setup};
use crate::error::Result;
use std::time::Instant;
use tilth_engine::World;

pub struct Checkpoints {
    every_s: f64,
    last: Instant,
}

impl Checkpoints {
    pub fn new(s: &Setup) -> Self {
        Self { every_s: s.sc.output.checkpoint_every, last: Instant::now() }
    }
}

impl Probe for Checkpoints {
    fn sample(&mut self, _: &At) -> Result<()> {
        Ok(())
    }

    fn wants_checkpoint(&self) -> bool {
        self.last.elapsed().as_secs_f64() >= self.every_s
    }

    fn checkpointed(&mut self) {
        self.last = Instant::now();
    }

    fn finish(&mut self, _: &World) -> Result<Finished> {
        Ok(Finished::default())
    }
}
