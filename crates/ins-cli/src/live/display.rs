//! The live readout (lossy sink): the Tracker's SPS, state colours
//! (green still, yellow moving, red calibrating or device lost), heading as a
//! compass arrow, position, velocity and every counter. On a terminal it
//! redraws a block in place a few times per second; otherwise it prints one
//! plain `key=value` line per period.

use crossterm::style::Stylize;
use crossterm::{cursor, queue, terminal};
use ins_core::Output;
use ins_core::pipeline::{Event, Overflow, Sink, Snapshot};
use ins_serial::live::{LiveEvent, LiveStats};
use nalgebra::Vector3;
use std::io::{self, Write};

/// How the readout is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DisplayMode {
    /// Redraw a coloured block in place.
    Terminal,
    /// One plain line per period.
    Plain,
}

/// The navigation state as the Tracker colours it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Start-up calibration: hold still (red).
    Calibrating,
    /// Still (green).
    Still,
    /// Moving (yellow).
    Moving,
    /// No device (red).
    Lost,
    /// Nothing yet.
    Waiting,
}

impl State {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            State::Calibrating => "calibrating",
            State::Still => "still",
            State::Moving => "moving",
            State::Lost => "lost",
            State::Waiting => "waiting",
        }
    }
}

/// Heading of the body x axis, degrees clockwise from north (ENU attitude).
pub fn heading_deg(o: &Output) -> f64 {
    let x = o.attitude * Vector3::x();
    x.x.atan2(x.y).to_degrees().rem_euclid(360.0)
}

/// The compass arrow for a heading: up when the x axis points north (7.2.7).
pub fn arrow(heading_deg: f64) -> &'static str {
    const ARROWS: [&str; 8] = ["↑", "↗", "→", "↘", "↓", "↙", "←", "↖"];
    ARROWS[((heading_deg.rem_euclid(360.0) / 45.0).round() as usize) % 8]
}

/// A rate for the readout: "—" until it is measured (the first second of a
/// run, where the counters still read 0), else one decimal.
pub fn rate_text(hz: f64) -> String {
    if hz.is_finite() && hz > 0.0 { format!("{hz:6.1}") } else { format!("{:>6}", "—") }
}

/// The heading for the readout: "—" before the first output and while the
/// start-up calibration runs (the attitude is not known yet), else the arrow
/// and degrees.
pub fn heading_text(last: Option<&Output>) -> String {
    match last {
        Some(o) if !o.calibrating => {
            let h = heading_deg(o);
            format!("{}  {h:5.1}°", arrow(h))
        }
        _ => "—".into(),
    }
}

/// Whether a port is a pseudo-terminal (the simulated device, another
/// program's pty), which has no baud rate.
pub fn is_pty(path: &str) -> bool {
    path.starts_with("/dev/pts/") || path == "/dev/ptmx" || path.starts_with("/dev/pty")
}

/// The port as the summary names it: `/dev/ttyACM0 @ 115200 baud`, or
/// `/dev/pts/3 (pseudo-terminal)`.
pub fn port_text(path: &str, baud: u32) -> String {
    if is_pty(path) { format!("{path} (pseudo-terminal)") } else { format!("{path} @ {baud} baud") }
}

/// The display sink.
pub struct DisplaySink {
    mode: DisplayMode,
    last: Option<Output>,
    state: State,
    /// Samples in the current state (shown under the Tracker's rectangle).
    in_state: u64,
    drawn: u16,
}

impl DisplaySink {
    /// A display in `mode`.
    pub fn new(mode: DisplayMode) -> Self {
        DisplaySink { mode, last: None, state: State::Waiting, in_state: 0, drawn: 0 }
    }

    fn state_now(&self, s: &Snapshot<LiveStats>) -> State {
        if !s.source.connected && s.source.connects > 0 {
            return State::Lost;
        }
        self.state
    }

    fn lines(&self, s: &Snapshot<LiveStats>) -> Vec<String> {
        let src = &s.source;
        let state = self.state_now(s);
        let label = match state {
            State::Calibrating => " CALIBRATING — hold still ".white().on_red().to_string(),
            State::Lost => " DEVICE LOST — reconnecting ".white().on_red().to_string(),
            State::Still => "   STILL   ".black().on_green().to_string(),
            State::Moving => "  MOVING   ".black().on_yellow().to_string(),
            State::Waiting => "  WAITING  ".black().on_white().to_string(),
        };
        let (pos, vel) = match &self.last {
            Some(o) => (o.position_m, o.velocity_mps),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let heading = heading_text(self.last.as_ref());
        let mut queues = String::new();
        for q in &s.queues {
            let extra = match q.overflow {
                Overflow::Drop => format!(" dropped {}", q.dropped),
                Overflow::Block { .. } => format!(" lost {}", q.lost),
            };
            queues.push_str(&format!("  {} {}/{}{extra}", q.name, q.high_water, q.capacity));
        }
        vec![
            format!(
                "ins live  {}  {}   run {:.0} s   (c recalibrate · r reset position · q quit)",
                src.port,
                if src.connected {
                    "connected".green().to_string()
                } else {
                    "disconnected".red().to_string()
                },
                s.elapsed_s
            ),
            format!(
                "SPS {}   device {} Hz   engine {} Hz   latency p99 {:.0} µs",
                rate_text(src.sps),
                rate_text(src.device_rate_hz),
                rate_text(s.engine.rate_hz),
                s.latency.p99_us
            ),
            format!("{label}  {} samples in this state   heading {heading}", self.in_state),
            format!("position  E {:8.3}  N {:8.3}  U {:8.3} m", pos.x, pos.y, pos.z),
            format!("velocity  E {:8.3}  N {:8.3}  U {:8.3} m/s", vel.x, vel.y, vel.z),
            format!(
                "mount {}   steps {} ({:.1} m)   speed bound acted {} (filter {})",
                s.engine.carried.name(),
                s.engine.pdr.steps,
                s.engine.pdr.distance_m,
                s.engine.speed_bounded,
                s.engine.filter_speed_bounded
            ),
            format!(
                "lines {}  samples {}  {}  | device lost {}×, reconnects {}, gaps {}, duplicates {}, rate changes {}",
                src.lines,
                src.samples,
                src.rejected,
                src.losses,
                src.connects.saturating_sub(1),
                src.gaps,
                src.duplicates,
                src.rate_changes
            ),
            format!(
                "engine: clock restarts {}, out-of-range samples {}, non-finite samples {}",
                s.engine.clock_restarts, s.engine.rejected_out_of_range, s.engine.rejected_nonfinite
            ),
            format!("queues (high-water/capacity){queues}"),
            format!("last: {}", src.last_notice.as_deref().unwrap_or("-")),
        ]
    }

    fn plain(&self, s: &Snapshot<LiveStats>) -> String {
        let src = &s.source;
        let (pos, vel) = match &self.last {
            Some(o) => (o.position_m, o.velocity_mps),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        // machine-read key=value: "-" where the readout shows "—"
        let hdg = match &self.last {
            Some(o) if !o.calibrating => format!("{:.1}", heading_deg(o)),
            _ => "-".into(),
        };
        let sps = if src.sps > 0.0 { format!("{:.1}", src.sps) } else { "-".into() };
        let dropped: u64 = s.queues.iter().map(|q| q.dropped).sum();
        let lost: u64 = s.queues.iter().map(|q| q.lost).sum();
        format!(
            "live t={:.1}s connected={} sps={sps} state={} pos_m={:.3},{:.3},{:.3} vel_mps={:.3},{:.3},{:.3} \
             heading_deg={hdg} mount={} steps={} speed_bounded={} lines={} samples={} rejected={} losses={} \
             connects={} dropped={dropped} lost={lost} clock_restarts={} range_rejected={}",
            s.elapsed_s,
            u8::from(src.connected),
            self.state_now(s).name(),
            pos.x,
            pos.y,
            pos.z,
            vel.x,
            vel.y,
            vel.z,
            s.engine.carried.name(),
            s.engine.pdr.steps,
            s.engine.speed_bounded,
            src.lines,
            src.samples,
            src.rejected.total(),
            src.losses,
            src.connects,
            s.engine.clock_restarts,
            s.engine.rejected_out_of_range
        )
    }

    fn draw(&mut self, s: &Snapshot<LiveStats>) -> io::Result<()> {
        let mut out = io::stdout().lock();
        match self.mode {
            DisplayMode::Plain => writeln!(out, "{}", self.plain(s))?,
            DisplayMode::Terminal => {
                if self.drawn > 0 {
                    queue!(out, cursor::MoveUp(self.drawn))?;
                }
                let lines = self.lines(s);
                for l in &lines {
                    queue!(out, cursor::MoveToColumn(0), terminal::Clear(terminal::ClearType::CurrentLine))?;
                    write!(out, "{l}\r\n")?;
                }
                self.drawn = lines.len() as u16;
            }
        }
        out.flush()
    }
}

impl Sink<LiveEvent, LiveStats> for DisplaySink {
    fn consume(&mut self, event: &Event<LiveEvent>) -> io::Result<()> {
        if let Event::Output { output, .. } = event {
            let state = if output.calibrating {
                State::Calibrating
            } else if output.still {
                State::Still
            } else {
                State::Moving
            };
            if state == self.state {
                self.in_state += 1;
            } else {
                self.state = state;
                self.in_state = 1;
            }
            self.last = Some(*output);
        }
        Ok(())
    }

    fn tick(&mut self, s: &Snapshot<LiveStats>) -> io::Result<()> {
        self.draw(s)
    }

    fn finish(&mut self, s: &Snapshot<LiveStats>) -> io::Result<()> {
        if self.mode == DisplayMode::Terminal { self.draw(s) } else { Ok(()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output(calibrating: bool) -> Output {
        Output { calibrating, ..Output::default() }
    }

    #[test]
    fn rates_read_a_dash_until_measured() {
        assert_eq!(rate_text(0.0).trim(), "—");
        assert_eq!(rate_text(f64::NAN).trim(), "—");
        assert_eq!(rate_text(85.64), "  85.6");
        // the columns stay where they are
        assert_eq!(rate_text(0.0).chars().count(), rate_text(85.6).chars().count());
    }

    #[test]
    fn heading_reads_a_dash_while_calibrating() {
        assert_eq!(heading_text(None), "—");
        assert_eq!(heading_text(Some(&output(true))), "—");
        let shown = heading_text(Some(&output(false)));
        assert!(shown.ends_with('°') && shown != "—", "{shown}");
    }

    #[test]
    fn a_pseudo_terminal_has_no_baud_rate() {
        assert_eq!(port_text("/dev/pts/3", 115_200), "/dev/pts/3 (pseudo-terminal)");
        assert_eq!(port_text("/dev/ttyACM0", 115_200), "/dev/ttyACM0 @ 115200 baud");
        assert!(!is_pty("/dev/rfcomm0"));
    }

    #[test]
    fn arrows_point_like_a_compass() {
        assert_eq!(arrow(0.0), "↑");
        assert_eq!(arrow(44.0), "↗");
        assert_eq!(arrow(90.0), "→");
        assert_eq!(arrow(181.0), "↓");
        assert_eq!(arrow(359.0), "↑");
        assert_eq!(arrow(-90.0), "←");
    }
}
