//! The network modes with the shipped default model (`models/default.npz`) on
//! every input format: `ann`, `ann-sillystatus` and `eskf` with the network as
//! the filter's detector, each over an Arduino log, a CSV recording, a raw
//! `ins-record` file and an MCAP file. Needs no `../shared/data`.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, read_trajectory, repo_root};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

fn run(args: &[&OsStr]) {
    let out = Command::new(BIN).args(args).output().expect("run ins-cli");
    assert!(out.status.success(), "ins-cli {:?} failed: {}", args, String::from_utf8_lossy(&out.stderr));
}

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

/// The four formats of one simulated step-and-stop walk (Arduino, record,
/// MCAP), plus the repository's CSV excerpt of a real foot-mounted walk.
fn inputs(dir: &TempDir) -> Vec<(&'static str, PathBuf)> {
    let log = dir.path().join("walk.log");
    run(&[
        os("simulate"),
        os("step-and-stop"),
        os("--out"),
        log.as_os_str(),
        os("--duration"),
        os("30"),
        os("--seed"),
        os("3"),
        os("--quiet"),
    ]);
    // the same lines as a raw recording of a live run (docs/input-formats.md)
    let text = std::fs::read_to_string(&log).unwrap();
    let mut raw = String::from("# ins-record v1 source=sim baud=115200 unix_ns=0\n");
    for (i, line) in text.lines().enumerate() {
        raw.push_str(&format!("{}\t{line}\n", (i as u64 + 1) * 11_627_907));
    }
    let record = dir.path().join("walk.raw");
    std::fs::write(&record, raw).unwrap();
    let mcap = dir.path().join("walk.mcap");
    run(&[
        os("replay"),
        log.as_os_str(),
        os("--mcap"),
        mcap.as_os_str(),
        os("--out"),
        dir.path().join("first.csv").as_os_str(),
        os("--quiet"),
    ]);
    vec![
        ("arduino", log),
        ("record", record),
        ("mcap", mcap),
        ("csv", repo_root().join("data/xio_short_walk_excerpt.csv")),
    ]
}

fn replay(input: &Path, out: &Path, extra: &[&OsStr]) -> (serde_json::Value, Vec<Vec<f64>>) {
    let summary = out.with_extension("json");
    let mut args = vec![os("replay"), input.as_os_str(), os("--out"), out.as_os_str()];
    args.extend([os("--summary"), summary.as_os_str(), os("--quiet")]);
    args.extend_from_slice(extra);
    run(&args);
    let s = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let (header, rows) = read_trajectory(out).unwrap();
    assert!(header.ends_with(",still,step_len_m,step_heading_deg"), "{header}");
    (s, rows)
}

#[test]
fn ann_modes_run_on_every_input_format_with_the_default_model() {
    let dir = TempDir::new("ann-formats").unwrap();
    let model = repo_root().join("models/default.npz");
    let eskf_ann = dir.path().join("eskf-ann.toml");
    std::fs::write(&eskf_ann, "mode = \"eskf\"\n[eskf]\ndetector = \"ann\"\n").unwrap();
    let modes: [(&str, Vec<&OsStr>); 3] = [
        ("ann", vec![os("--mode"), os("ann")]),
        ("ann-sillystatus", vec![os("--mode"), os("ann-sillystatus")]),
        ("eskf", vec![os("--config"), eskf_ann.as_os_str()]),
    ];
    for (format, input) in inputs(&dir) {
        let mut tracks = Vec::new();
        for (mode, args) in &modes {
            let out = dir.path().join(format!("{format}-{mode}.csv"));
            let mut extra = args.clone();
            extra.extend([os("--model"), model.as_os_str()]);
            let (s, rows) = replay(&input, &out, &extra);
            let what = format!("{format} / {mode}");
            assert_eq!(s["format"], format, "{what}");
            assert_eq!(s["mode"], *mode, "{what}");
            assert!(rows.len() > 1000, "{what}: {} rows", rows.len());
            assert!(rows.iter().all(|r| r.iter().all(|v| v.is_finite())), "{what}: non-finite output");
            // the network decides: neither all still nor never still
            let still = s["navigation"]["still_fraction"].as_f64().unwrap();
            assert!(still > 0.02 && still < 0.98, "{what}: still fraction {still}");
            tracks.push(rows);
        }
        // the detector runs in every mode: ann and ann-sillystatus differ only by
        // the attitude resets, so their still columns are the same
        let col = |rows: &[Vec<f64>]| rows.iter().map(|r| r[r.len() - 1]).collect::<Vec<_>>();
        assert_eq!(col(&tracks[0]), col(&tracks[1]), "{format}: ann and ann-sillystatus still columns");
    }
    // the Arduino log and its raw recording are the same samples: same trajectory
    let a = read_trajectory(&dir.path().join("arduino-ann.csv")).unwrap();
    let r = read_trajectory(&dir.path().join("record-ann.csv")).unwrap();
    assert_eq!(a, r, "arduino and record replays differ");
}

/// Without `--model` the ANN modes run the embedded `models/default.npz`, the
/// same network as the file, and the summary and the report line say so.
#[test]
fn ann_modes_without_a_model_run_the_embedded_default_and_name_it() {
    let dir = TempDir::new("ann-embedded").unwrap();
    let input = repo_root().join("data/xio_short_walk_excerpt.csv");
    let file_model = repo_root().join("models/default.npz");
    for mode in ["ann", "ann-sillystatus"] {
        let embedded = dir.path().join(format!("{mode}-embedded.csv"));
        let (s, rows) = replay(&input, &embedded, &[os("--mode"), os(mode)]);
        assert_eq!(s["model"], "embedded:models/default.npz", "{mode}");
        let from_file = dir.path().join(format!("{mode}-file.csv"));
        let (f, file_rows) =
            replay(&input, &from_file, &[os("--mode"), os(mode), os("--model"), file_model.as_os_str()]);
        assert_eq!(f["model"], file_model.display().to_string(), "{mode}");
        assert_eq!(rows, file_rows, "{mode}: the embedded model is models/default.npz");
        // the text report names it too
        let out = std::process::Command::new(BIN)
            .args(["replay"])
            .arg(&input)
            .args(["--mode", mode])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(&format!("mode {mode}, model embedded:models/default.npz")), "{text}");
    }
    // a mode that uses no network names none
    let (s, _) = replay(&input, &dir.path().join("eskf.csv"), &[]);
    assert!(s.get("model").is_none(), "{s}");
}
