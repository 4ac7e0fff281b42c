//! The trajectory logger of a live run (lossless): the same CSV as
//! `ins-cli replay --out`, and the navigation summary.

use crate::trajectory::{NavigationSummary, SummaryBuilder, TrajectoryWriter};
use ins_core::config::NavFrame;
use ins_core::pipeline::{Event, Sink, Snapshot};
use ins_serial::live::{LiveEvent, LiveStats};
use std::fs::File;
use std::io::{self, BufWriter};
use std::sync::{Arc, Mutex};

/// Where the trajectory sink leaves its summary when the run ends.
pub type NavigationSlot = Arc<Mutex<Option<NavigationSummary>>>;

/// Writes every output (optionally to a CSV) and builds the summary.
pub struct TrajectorySink {
    writer: Option<TrajectoryWriter<BufWriter<File>>>,
    summary: SummaryBuilder,
    slot: NavigationSlot,
}

impl TrajectorySink {
    /// A sink writing to `file` (if any) in `frame`.
    pub fn new(file: Option<File>, frame: NavFrame, slot: NavigationSlot) -> io::Result<Self> {
        let writer = match file {
            Some(f) => Some(TrajectoryWriter::new(BufWriter::new(f), frame)?),
            None => None,
        };
        Ok(TrajectorySink { writer, summary: SummaryBuilder::default(), slot })
    }
}

impl Sink<LiveEvent, LiveStats> for TrajectorySink {
    fn consume(&mut self, event: &Event<LiveEvent>) -> io::Result<()> {
        if let Event::Output { output, .. } = event {
            self.summary.push(output);
            if let Some(w) = self.writer.as_mut() {
                w.write(output)?;
            }
        }
        Ok(())
    }

    fn tick(&mut self, _: &Snapshot<LiveStats>) -> io::Result<()> {
        if let Some(w) = self.writer.as_mut() {
            w.flush()?;
        }
        Ok(())
    }

    fn finish(&mut self, _: &Snapshot<LiveStats>) -> io::Result<()> {
        if let Some(w) = self.writer.as_mut() {
            w.flush()?;
        }
        if let Ok(mut g) = self.slot.lock() {
            *g = Some(self.summary.navigation());
        }
        Ok(())
    }
}
