//! `cargo run --release -p ins-fuzz -- --target all --inputs 10000000`
//!
//! Options: `--target all|arduino|csv|mcap|config|npz`, `--inputs N` (in all,
//! shared equally by the targets), `--seed S`, `--corpus DIR` (default
//! `fuzz/corpus`), `--save DIR` (write the inputs that failed there).
//!
//! Each target runs in a child process (this program with `--worker`), so
//! that an input that aborts the process (a failed allocation, a stack
//! overflow) is reported with the input and the run goes on with the rest.

use ins_fuzz::{Target, run_target};
use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

/// Aborts after which a target is given up (each costs a new process).
const MAX_ABORTS: u64 = 10;

struct Args {
    targets: Vec<Target>,
    inputs: u64,
    seed: u64,
    corpus: PathBuf,
    save: Option<PathBuf>,
    worker: bool,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        targets: Target::ALL.to_vec(),
        inputs: 100_000,
        seed: 1,
        corpus: PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/corpus")),
        save: None,
        worker: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(x) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{x} needs a value"));
        match x.as_str() {
            "--target" => {
                let v = value()?;
                if v != "all" {
                    let t = Target::ALL.iter().find(|t| t.name() == v).ok_or_else(|| {
                        format!("unknown target {v:?}; expected all, arduino, csv, mcap, config or npz")
                    })?;
                    a.targets = vec![*t];
                }
            }
            "--inputs" => {
                a.inputs = value()?.replace('_', "").parse().map_err(|e| format!("--inputs: {e}"))?
            }
            "--seed" => a.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--corpus" => a.corpus = PathBuf::from(value()?),
            "--save" => a.save = Some(PathBuf::from(value()?)),
            "--worker" => a.worker = true,
            _ => {
                return Err(
                    "usage: ins-fuzz [--target T] [--inputs N] [--seed S] [--corpus DIR] [--save DIR]".into(),
                );
            }
        }
    }
    Ok(a)
}

fn save(dir: &Option<PathBuf>, name: String, input: &[u8]) {
    if let Some(dir) = dir {
        let _ = std::fs::create_dir_all(dir);
        let _ = std::fs::write(dir.join(name), input);
    }
}

/// `--worker`: one target in this process; the last line is
/// `RESULT inputs accepted samples failed slowest_s`.
fn worker(a: &Args) -> ExitCode {
    ins_fuzz::quiet_panics();
    let t = a.targets[0];
    match run_target(t, &a.corpus.join(t.name()), a.inputs, a.seed) {
        Ok(r) => {
            println!("{r}");
            for (k, f) in r.failures.iter().enumerate() {
                save(&a.save, format!("{}-{}-{k}", t.name(), a.seed), &f.input);
            }
            println!("RESULT {} {} {} {} {}", r.inputs, r.accepted, r.samples, r.failed, r.slowest_s);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{}: {e}", t.name());
            ExitCode::from(2)
        }
    }
}

fn main() -> ExitCode {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if a.worker {
        return worker(&a);
    }
    let Ok(me) = std::env::current_exe() else { return ExitCode::FAILURE };
    let per = a.inputs / a.targets.len() as u64;
    let started = Instant::now();
    let (mut total, mut failures) = (0u64, 0u64);
    for t in &a.targets {
        let t0 = Instant::now();
        let shm = std::path::Path::new("/dev/shm");
        let last = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() }.join(format!(
            "ins-fuzz-last-{}-{}",
            t.name(),
            std::process::id()
        ));
        let (mut left, mut seed) = (per, a.seed);
        let (mut done, mut accepted, mut samples, mut failed, mut slowest, mut aborts) =
            (0, 0, 0, 0, 0.0f64, 0);
        while left > 0 {
            let mut cmd = Command::new(&me);
            cmd.args([
                "--worker",
                "--target",
                t.name(),
                "--inputs",
                &left.to_string(),
                "--seed",
                &seed.to_string(),
            ])
            .arg("--corpus")
            .arg(&a.corpus)
            .env("INS_FUZZ_LAST", &last)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
            if let Some(s) = &a.save {
                cmd.arg("--save").arg(s);
            }
            let Ok(out) = cmd.output() else { return ExitCode::FAILURE };
            let stdout = String::from_utf8_lossy(&out.stdout);
            if let Some(res) = stdout.lines().find_map(|l| l.strip_prefix("RESULT ")) {
                let v: Vec<f64> = res.split(' ').filter_map(|x| x.parse().ok()).collect();
                if let [n, acc, smp, f, slow] = v[..] {
                    (done, accepted, samples, failed) =
                        (done + n as u64, accepted + acc as u64, samples + smp as u64, failed + f as u64);
                    slowest = slowest.max(slow);
                }
                for l in stdout.lines().filter(|l| l.starts_with("  ")) {
                    println!("{}{l}", t.name());
                }
                break;
            }
            // the worker died: the input it was running is in `last`
            let bytes = std::fs::read(&last).unwrap_or_default();
            let word = |at: usize| {
                let mut i = [0u8; 8];
                i.copy_from_slice(bytes.get(at..at + 8).unwrap_or(&[0; 8]));
                u64::from_le_bytes(i)
            };
            let (k, n) = (word(0), word(8) as usize);
            let input = bytes.get(16..16 + n).unwrap_or_default();
            let stderr = String::from_utf8_lossy(&out.stderr);
            let why = stderr.lines().next().unwrap_or("killed").to_string();
            println!(
                "{}: ABORT at input {k} of seed {seed}: {why} ({} bytes: {:?})",
                t.name(),
                input.len(),
                String::from_utf8_lossy(&input[..input.len().min(120)])
            );
            save(&a.save, format!("{}-abort-{seed}", t.name()), input);
            aborts += 1;
            failed += 1;
            done += k + 1;
            left = left.saturating_sub(k + 1);
            seed += 1_000_003;
            if aborts >= MAX_ABORTS {
                println!("{}: stopped after {aborts} aborts, {left} inputs not run", t.name());
                break;
            }
        }
        let _ = std::fs::remove_file(&last);
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "{:8} {done:>10} inputs in {wall:7.1} s ({:>8.0}/s), {accepted:>9} accepted, {samples:>11} samples checked, slowest {:.1} ms, {failed} failures ({aborts} aborts)",
            t.name(),
            done as f64 / wall.max(1e-9),
            1e3 * slowest
        );
        total += done;
        failures += failed;
    }
    println!("{total} inputs in {:.1} s, {failures} failures", started.elapsed().as_secs_f64());
    if failures > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}
