//! Golden outputs of the default configuration: the x-io loops (closed-loop
//! error 2D and 3D), the 40 pyshoe VICON trials (per trial ARMSE-2D/3D, causal
//! and smoothed, and their means) and the simulated cases of
//! `ins-cli experiments --modes eskf --seed 1` (error at the end 2D/3D, still
//! recall, false still), recomputed with the real binary and compared with
//! `tests/golden/default.json`, one number per line (rounded to 1e-6 m).
//!
//! A change that moves any of these numbers must update the file in the same
//! commit (and say by how much, which the diff of the file shows):
//!
//! ```text
//! INS_UPDATE_GOLDEN=1 cargo test -p ins-cli --test golden
//! ```
//!
//! Needs `../shared/data` (skipped with a message where it is absent, a failure
//! under `CI=true`).

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, shared_data};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");
/// The golden file, `tests/golden/default.json` of this checkout.
const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/default.json");
const REGENERATE: &str = "INS_UPDATE_GOLDEN=1 cargo test -p ins-cli --test golden";
/// Both sides are rounded to 1e-6: allow one unit in the last place, so that
/// a value on a rounding boundary does not flip the test across machines.
const TOLERANCE: f64 = 1.01e-6;

type Golden = BTreeMap<String, Option<f64>>;

fn round6(x: f64) -> Option<f64> {
    x.is_finite().then(|| (x * 1e6).round() / 1e6)
}

fn num(v: &serde_json::Value) -> Option<f64> {
    v.as_f64().and_then(round6)
}

fn run(args: &[&std::ffi::OsStr]) -> String {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(out.status.success(), "ins-cli {:?} failed:\n{}", args, String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The real recordings through one `ins-cli eval`.
fn recordings(data: &Path, dir: &Path, g: &mut Golden) {
    let json = dir.join("eval.json");
    run(&[
        "eval".as_ref(),
        data.join("pyshoe_vicon").as_os_str(),
        data.join("xio_short_walk.csv").as_os_str(),
        data.join("xio_long_walk.csv").as_os_str(),
        "--json".as_ref(),
        json.as_os_str(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let mut pyshoe = 0;
    let mut smoothed_3d = Vec::new();
    for r in v["results"].as_array().unwrap() {
        let name = r["name"].as_str().unwrap();
        if r["armse"].is_null() {
            let l = &r["loop_"];
            g.insert(format!("xio/{name}/final_error_2d_m"), num(&l["loop_error_2d_m"]));
            g.insert(format!("xio/{name}/final_error_3d_m"), num(&l["loop_error_3d_m"]));
            continue;
        }
        pyshoe += 1;
        let (a, s) = (&r["armse"], &r["armse_smoothed"]);
        g.insert(format!("pyshoe/{name}/armse_2d_m"), num(&a["armse_2d_m"]));
        g.insert(format!("pyshoe/{name}/armse_3d_m"), num(&a["armse_3d_m"]));
        g.insert(format!("pyshoe/{name}/armse_2d_smoothed_m"), num(&s["armse_2d_m"]));
        g.insert(format!("pyshoe/{name}/armse_3d_smoothed_m"), num(&s["armse_3d_m"]));
        smoothed_3d.extend(s["armse_3d_m"].as_f64());
    }
    assert_eq!(pyshoe, 40, "expected the 40 pyshoe trials");
    let t = &v["totals"];
    g.insert("pyshoe_mean/armse_2d_m".into(), num(&t["mean_armse_2d_m"]));
    g.insert("pyshoe_mean/armse_3d_m".into(), num(&t["mean_armse_3d_m"]));
    g.insert("pyshoe_mean/armse_2d_smoothed_m".into(), num(&t["mean_armse_2d_smoothed_m"]));
    let m3 = smoothed_3d.iter().sum::<f64>() / smoothed_3d.len() as f64;
    g.insert("pyshoe_mean/armse_3d_smoothed_m".into(), round6(m3));
}

/// The simulated cases through `ins-cli experiments --modes eskf --seed 1`.
fn simulated(dir: &Path, g: &mut Golden) {
    let out = dir.join("experiments");
    run(&[
        "experiments".as_ref(),
        "--modes".as_ref(),
        "eskf".as_ref(),
        "--seed".as_ref(),
        "1".as_ref(),
        "--quiet".as_ref(),
        "--out-dir".as_ref(),
        out.as_os_str(),
    ]);
    let text = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let eskf = header.iter().position(|c| *c == "eskf").expect("an eskf column in summary.csv");
    for l in lines {
        // group "case II (hand, 150.0 s)", label (may be quoted: it holds a comma), value
        let case = l
            .trim_start_matches('"')
            .strip_prefix("case ")
            .and_then(|s| s.split_whitespace().next())
            .unwrap();
        let metric = if l.contains("error at the end, 2D") {
            "end_error_2d_m"
        } else if l.contains("error at the end, 3D") {
            "end_error_3d_m"
        } else if l.contains("still lines found") {
            "still_recall"
        } else if l.contains("moving lines called still") {
            "false_still"
        } else {
            panic!("summary.csv: unknown row {l}")
        };
        let value = l.rsplit(',').nth(header.len() - 1 - eskf).unwrap();
        g.insert(format!("sim_seed1/{case}/{metric}"), value.parse::<f64>().ok().and_then(round6));
    }
}

fn to_text(g: &Golden) -> String {
    let mut s = format!("{{\n  \"_regenerate\": \"{REGENERATE}\"");
    for (k, v) in g {
        let v = v.map_or_else(|| "null".to_string(), |x| format!("{x:.6}"));
        s.push_str(&format!(",\n  \"{k}\": {v}"));
    }
    s.push_str("\n}\n");
    s
}

fn from_text(text: &str) -> Golden {
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    v.as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| !k.starts_with('_'))
        .map(|(k, v)| (k.clone(), v.as_f64()))
        .collect()
}

#[test]
fn the_default_configuration_reproduces_the_golden_outputs() {
    let Some(data) = shared_data("the_default_configuration_reproduces_the_golden_outputs") else { return };
    let dir = TempDir::new("golden").unwrap();
    let started = std::time::Instant::now();
    let mut now = Golden::new();
    recordings(&data, dir.path(), &mut now);
    simulated(dir.path(), &mut now);
    eprintln!("golden outputs recomputed in {:.1} s", started.elapsed().as_secs_f64());
    let path = std::path::Path::new(GOLDEN);
    if std::env::var("INS_UPDATE_GOLDEN").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, to_text(&now)).unwrap();
        eprintln!("wrote {} ({} numbers)", path.display(), now.len());
        return;
    }
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}; write it with `{REGENERATE}`", path.display()));
    let old = from_text(&text);
    let mut diffs = Vec::new();
    for k in old.keys().chain(now.keys().filter(|k| !old.contains_key(*k))) {
        let (o, n) = (old.get(k).copied().flatten(), now.get(k).copied().flatten());
        let same = match (o, n) {
            (Some(a), Some(b)) => (a - b).abs() <= TOLERANCE,
            (None, None) => old.contains_key(k) == now.contains_key(k),
            _ => false,
        };
        if !same {
            let f = |x: Option<f64>, present: bool| match (x, present) {
                (Some(x), _) => format!("{x:.6}"),
                (None, true) => "null".into(),
                (None, false) => "absent".into(),
            };
            let delta = match (o, n) {
                (Some(a), Some(b)) => format!("{:+.6}", b - a),
                _ => String::new(),
            };
            diffs.push(format!(
                "  {k:<60} old {:>12} new {:>12} {delta}",
                f(o, old.contains_key(k)),
                f(n, now.contains_key(k))
            ));
        }
    }
    assert!(
        diffs.is_empty(),
        "{} of {} golden numbers differ from {}:\n{}\nIf the change is intended, regenerate the file and commit it with the change:\n  {REGENERATE}",
        diffs.len(),
        old.len().max(now.len()),
        path.display(),
        diffs.join("\n")
    );
}
