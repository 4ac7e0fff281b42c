//! `ins-cli`: the command line of the `ins` inertial navigation engine.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = ins_cli::Cli::parse();
    match ins_cli::run(cli) {
        Ok(code) => code,
        Err(err) if ins_cli::is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", ins_cli::error_message(&err));
            ExitCode::FAILURE
        }
    }
}
