//! The `ins-cli` command line: thin translation from arguments and files to the
//! `ins-core` engine and the `ins-serial` readers. One module per subcommand.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// `print!` for the command's report on stdout, without `print!`'s panic when
/// stdout is closed early (`ins-cli eval … | head`): see [`stdout_write`].
macro_rules! out {
    ($($arg:tt)*) => { $crate::stdout_write(format_args!($($arg)*), false) };
}

/// `println!` without the panic on a closed stdout: see [`stdout_write`].
macro_rules! outln {
    () => { $crate::stdout_write(format_args!(""), true) };
    ($($arg:tt)*) => { $crate::stdout_write(format_args!($($arg)*), true) };
}

pub mod cli_doc;
pub mod commands;
pub mod live;
pub mod outputs;
pub mod plots;
pub mod sinks;
pub mod time;
pub mod trajectory;

/// Real-time inertial navigation from 9-DOF IMU data (thesis: Tejmlová 2017).
#[derive(Debug, Parser)]
#[command(name = "ins-cli", version, about, long_about = None)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the engine over a recording and write the trajectory.
    Replay(commands::replay::ReplayArgs),
    /// Print or check the configuration.
    Config(commands::config::ConfigArgs),
    /// Replay the embedded default recording (a real foot-mounted walk).
    Demo(commands::demo::DemoArgs),
    /// Accuracy on recordings with (pyshoe layout) or without truth.
    Eval(commands::eval::EvalArgs),
    /// PNG figures (trajectory, position, velocity, state) and a summary of a
    /// trajectory CSV, an MCAP file, or a raw recording.
    Report(commands::report::ReportArgs),
    /// Train a TDNN motion-state detector from labelled recordings.
    Train(Box<commands::train::TrainArgs>),
    /// Estimate accelerometer, magnetometer and gyroscope calibration from a recording.
    Calibrate(Box<commands::calibrate::CalibrateArgs>),
    /// Local magnetic field (World Magnetic Model) at a place and date.
    Field(commands::field::FieldArgs),
    /// Write a simulated recording of the thesis device (Arduino lines) and its ground truth.
    Simulate(commands::simulate::SimulateArgs),
    /// Regenerate the thesis' Tables 8.1–8.8 (cases I–V, step and stop) on simulated recordings.
    Experiments(commands::experiments::ExperimentsArgs),
    /// Track a device live on a serial port (or the simulated device: --sim SCENARIO).
    Live(commands::live::LiveArgs),
    /// Store every line from a serial port with its host time, for an exact replay.
    Record(commands::record::RecordArgs),
    /// MCAP file tools: `mcap recover IN OUT` completes a file cut short (a killed run).
    Mcap(commands::mcap::McapArgs),
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Replay(a) => commands::replay::run(a),
        Command::Config(a) => commands::config::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Eval(a) => commands::eval::run(a),
        Command::Train(a) => commands::train::run(*a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Experiments(a) => commands::experiments::run(a),
        Command::Calibrate(a) => commands::calibrate::run(*a),
        Command::Field(a) => commands::field::run(a),
        Command::Live(a) => commands::live::run(a),
        Command::Record(a) => commands::record::run(a),
        Command::Report(a) => commands::report::run(a),
        Command::Mcap(a) => commands::mcap::run(a),
    }
}

/// Write one piece of the report to stdout (the `out!`/`outln!` macros).
///
/// A reader that has gone away (`| head`, a closed pager) ends the process
/// quietly with status 0, as `ripgrep` and the coreutils do — the report was
/// wanted only that far. Files the command writes itself (trajectory CSV,
/// MCAP) are written through their own handles and report their own errors;
/// this is only the text on the terminal. Any other write error goes to
/// stderr once and ends the process with failure instead of a panic.
#[doc(hidden)]
pub fn stdout_write(args: std::fmt::Arguments<'_>, newline: bool) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let r = out.write_fmt(args).and_then(|()| if newline { out.write_all(b"\n") } else { Ok(()) });
    if let Err(e) = r {
        exit_on_stdout_error(&e);
    }
}

/// The ending of [`stdout_write`] for a failed write.
fn exit_on_stdout_error(e: &std::io::Error) -> ! {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        std::process::exit(0);
    }
    eprintln!("error: writing to stdout: {e}");
    std::process::exit(1);
}

/// The message of an error and its causes, joined by `: ` as anyhow's `{:#}`,
/// but leaving out a cause whose text the message already holds (an error
/// that names its I/O cause in its own text and also returns it as its
/// `source` would otherwise print it twice).
pub fn error_message(err: &anyhow::Error) -> String {
    let mut msg = err.to_string();
    for cause in err.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}

/// Whether an error chain ends in a closed stdout pipe (`ins-cli replay -o - | head`):
/// `main` then exits quietly with status 0, like [`stdout_write`].
pub fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|c| {
        c.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_already_in_the_message_is_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let read = ins_serial::ReadError::Open { name: "a.csv".into(), error: io };
        let err = anyhow::Error::new(read).context("evaluating a.csv");
        assert_eq!(error_message(&err), "evaluating a.csv: a.csv: No such file");
        let plain = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_message(&plain), "outer: inner");
    }
}
