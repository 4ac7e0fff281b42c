//! The sinks of a live run: the trajectory logger (lossless: the same CSV as
//! `ins-cli replay --out`, and the navigation summary), and the MCAP logger
//! and rerun viewer ([`FrameSinkAdapter`], behind dropping rings).

use crate::sinks::FrameSink;
use crate::trajectory::{NavigationSummary, SummaryBuilder, TrajectoryWriter};
use ins_core::config::NavFrame;
use ins_core::pipeline::{Event, Sink, Snapshot};
use ins_core::units::Units;
use ins_serial::live::{LineDecoder, LiveEvent, LiveStats};
use ins_serial::{Marks, Record};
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

/// Where a [`FrameSinkAdapter`] leaves its sink's report when the run ends.
pub type ReportSlot<R> = Arc<Mutex<Option<R>>>;

/// Runs a [`FrameSink`] (the MCAP logger, the rerun viewer) as a live
/// pipeline sink: input lines are decoded again on the sink's own thread
/// (with a [`LineDecoder`] fed the same lines and losses as the source's, so
/// the samples and their times are the source's), outputs are passed on, the
/// tick flushes what the sink batches. Live, these sinks sit behind a
/// dropping ring: the engine never waits for them; what a full ring drops is
/// counted in the run's queue counters.
pub struct FrameSinkAdapter<S: FrameSink> {
    sink: Option<S>,
    decoder: LineDecoder,
    slot: ReportSlot<S::Report>,
}

impl<S: FrameSink> FrameSinkAdapter<S> {
    /// Wrap `sink`; `units` are those of the source (to decode the lines alike).
    pub fn new(sink: S, units: Units, slot: ReportSlot<S::Report>) -> Self {
        FrameSinkAdapter { sink: Some(sink), decoder: LineDecoder::new(units), slot }
    }
}

fn io_err(e: anyhow::Error) -> io::Error {
    io::Error::other(format!("{e:#}"))
}

impl<S: FrameSink> Sink<LiveEvent, LiveStats> for FrameSinkAdapter<S> {
    fn consume(&mut self, event: &Event<LiveEvent>) -> io::Result<()> {
        let Some(sink) = self.sink.as_mut() else { return Ok(()) };
        match event {
            Event::Input(LiveEvent::Line { host_ns, line, bytes, rejected: None }) => {
                // the source accepted this line, so it decodes; a line that
                // does not (impossible short of a bug) is skipped, not fatal
                if let Ok((sample, raw)) = self.decoder.decode(bytes.as_bytes(), *host_ns) {
                    let r = Record { line: *line, sample, raw: Some(raw), marks: Marks::default() };
                    sink.input_at(&r, *host_ns).map_err(io_err)?;
                }
            }
            Event::Input(LiveEvent::Lost { .. }) => self.decoder.interrupt(),
            Event::Input(_) | Event::Command { .. } => {}
            Event::Output { output, .. } => sink.output(output).map_err(io_err)?,
        }
        Ok(())
    }

    fn tick(&mut self, _: &Snapshot<LiveStats>) -> io::Result<()> {
        match self.sink.as_mut() {
            Some(s) => s.idle().map_err(io_err),
            None => Ok(()),
        }
    }

    fn finish(&mut self, _: &Snapshot<LiveStats>) -> io::Result<()> {
        let Some(sink) = self.sink.take() else { return Ok(()) };
        let report = sink.finish().map_err(io_err)?;
        if let Ok(mut g) = self.slot.lock() {
            *g = Some(report);
        }
        Ok(())
    }
}
