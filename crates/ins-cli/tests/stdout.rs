//! The report on stdout when its reader has gone (`ins-cli … | head`): the
//! process ends quietly with status 0 instead of panicking in `println!`.

#![allow(clippy::expect_used, missing_docs)]

use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

#[test]
fn closed_stdout_ends_quietly() {
    // A pipe whose reading end is closed before the command starts: its first
    // write to stdout fails with EPIPE (Rust ignores SIGPIPE).
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    let out = Command::new(BIN)
        .args(["config", "--default"])
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .output()
        .expect("run ins-cli");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "ins-cli panicked on a closed stdout: {stderr}");
    assert!(out.status.success(), "status {:?}, stderr: {stderr}", out.status);
    assert!(stderr.is_empty(), "nothing to say on stderr for a reader that has gone: {stderr}");
}

#[test]
fn open_stdout_gets_the_whole_report() {
    let out = Command::new(BIN).args(["config", "--default"]).output().expect("run ins-cli");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(text.contains("[eskf]"), "default configuration printed: {text}");
}
