//! Structured fuzzing of every reader, on the stable toolchain (`cargo fuzz`
//! needs nightly): a seeded mutation loop over the committed corpus in
//! `fuzz/corpus/<target>/` (valid files of each format and variants).
//!
//! Each input must not panic (caught with [`std::panic::catch_unwind`] and
//! reported with the input), must return within a time bound, and every
//! sample a reader delivers must be finite. An abort (a failed allocation, a
//! stack overflow) ends the process and is found that way.
//!
//! | target | reader |
//! |---|---|
//! | `arduino` | [`ins_serial::arduino::parse_bytes`] per line, [`ins_serial::SampleReader`] as Arduino, raw record and auto |
//! | `csv` | [`ins_serial::SampleReader`] as CSV and auto |
//! | `mcap` | [`ins_serial::read_all`] as MCAP ([`ins_serial::mcap::read_mcap`]) |
//! | `config` | [`ins_core::Config::from_toml`] and `validate`, [`ins_core::calibration_file::CalibrationFile::from_toml`] |
//! | `npz` | [`ins_core::tdnn::TdnnModel::from_npz`] |

use ins_core::Sample;
use ins_core::units::Units;
use ins_serial::{Format, SampleReader};
use std::fmt;
use std::path::Path;
use std::time::{Duration, Instant};

/// A reader under test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Arduino lines (and raw records, and format detection).
    Arduino,
    /// CSV recordings.
    Csv,
    /// MCAP files.
    Mcap,
    /// Configuration and calibration TOML.
    Config,
    /// Network models (`.npz`).
    Npz,
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 5] = [Target::Arduino, Target::Csv, Target::Mcap, Target::Config, Target::Npz];

    /// The name on the command line and of the corpus folder.
    pub fn name(self) -> &'static str {
        match self {
            Target::Arduino => "arduino",
            Target::Csv => "csv",
            Target::Mcap => "mcap",
            Target::Config => "config",
            Target::Npz => "npz",
        }
    }

    fn text(self) -> bool {
        matches!(self, Target::Arduino | Target::Csv | Target::Config)
    }

    /// Tokens the mutator inserts.
    fn dictionary(self) -> &'static [&'static [u8]] {
        match self {
            Target::Arduino => &[
                b" ",
                b"\n",
                b"\r\n",
                b"-",
                b"0",
                b"4294967295",
                b"-2147483648",
                b"99999999999999999999",
                b"# lost\n",
                b"# connected\n",
                b"# recalibrate\n",
                b"# ins-record v1\n",
                b"\t",
                b"\xff",
            ],
            Target::Csv => &[
                b",",
                b"\n",
                b"\"",
                b"1e308",
                b"-1e308",
                b"nan",
                b"inf",
                b"-0",
                b"1e-320",
                b"(rad/s)",
                b"(m/s^2)",
                b"(gauss)",
                b"Magnetometer X (uT)",
                b"Button",
                b"Time (s)",
                b"\xef\xbb\xbf",
                b"9999999999",
            ],
            Target::Config => &[
                b"=",
                b"\n",
                b"[",
                b"]",
                b"\"",
                b"nan",
                b"inf",
                b"-inf",
                b"1e308",
                b"-1",
                b"0",
                b"1000000000",
                b"true",
                b"[detector]\n",
                b"[eskf.filter]\n",
                b"mode = \"eskf\"\n",
                b"{",
                b"}",
                b"'''",
            ],
            Target::Mcap | Target::Npz => &[
                b"\x00\x00\x00\x00",
                b"\xff\xff\xff\xff",
                b"\xff\xff\xff\xff\xff\xff\xff\x7f",
                b"\x00\x00\x00\x80",
                b"PK\x03\x04",
                b"\x93NUMPY",
                b"\x89MCAP0\r\n",
                b"<f8",
                b"(1000000000,)",
                b"'shape': (",
            ],
        }
    }
}

/// An input that failed, and how.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The input.
    pub input: Vec<u8>,
    /// The panic message, the non-finite value or the time taken.
    pub what: String,
}

/// What a run of one target did.
#[derive(Debug, Clone)]
pub struct Report {
    /// The target.
    pub target: Target,
    /// Inputs run.
    pub inputs: u64,
    /// Inputs the reader accepted (gave samples or a value).
    pub accepted: u64,
    /// Samples the readers delivered, all checked finite.
    pub samples: u64,
    /// Wall time, s.
    pub wall_s: f64,
    /// The slowest input, s.
    pub slowest_s: f64,
    /// Failed inputs (the first 20 kept).
    pub failures: Vec<Failure>,
    /// Failed inputs counted.
    pub failed: u64,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:8} {:>10} inputs in {:7.1} s ({:>8.0}/s), {:>9} accepted, {:>11} samples checked, slowest {:.1} ms, {} failures",
            self.target.name(),
            self.inputs,
            self.wall_s,
            self.inputs as f64 / self.wall_s.max(1e-9),
            self.accepted,
            self.samples,
            1e3 * self.slowest_s,
            self.failed
        )?;
        for x in &self.failures {
            write!(
                f,
                "\n  {} ({} bytes: {:?})",
                x.what,
                x.input.len(),
                String::from_utf8_lossy(&x.input[..x.input.len().min(120)])
            )?;
        }
        Ok(())
    }
}

/// A small, fast generator (xorshift64*), seeded.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// Seeded (0 is replaced).
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// Longest input the mutator makes.
pub const MAX_INPUT: usize = 64 * 1024;

/// Numbers written into text in place of a number.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "1e308",
    "-1e308",
    "1e309",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "4294967295",
    "4294967296",
    "-2147483649",
    "18446744073709551616",
    "0.000000001",
    "1e-320",
    "65535",
    "32767",
    "-32768",
    "3.4e38",
    "",
];

/// One mutated input from `base` (and `other`, for splices).
pub fn mutate(rng: &mut Rng, target: Target, base: &[u8], other: &[u8]) -> Vec<u8> {
    let mut v = base.to_vec();
    let rounds = 1 + rng.below(8);
    for _ in 0..rounds {
        let len = v.len();
        match rng.below(if target.text() { 11 } else { 10 }) {
            0 if len > 0 => {
                let i = rng.below(len);
                v[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                v[i] = rng.next_u64() as u8;
            }
            2 => {
                let i = rng.below(len + 1);
                let n = 1 + rng.below(8);
                let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
                v.splice(i..i, bytes);
            }
            3 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                v.drain(i..i + n);
            }
            4 if len > 0 => {
                // duplicate a range (repeated lines, records)
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(256));
                let part = v[i..i + n].to_vec();
                let at = rng.below(v.len() + 1);
                v.splice(at..at, part);
            }
            5 => {
                let d = target.dictionary();
                let tok = d[rng.below(d.len())];
                let i = rng.below(len + 1);
                v.splice(i..i, tok.iter().copied());
            }
            6 if !other.is_empty() => {
                // splice: a head of this one and a tail of the other
                let i = rng.below(len + 1);
                let j = rng.below(other.len());
                v.truncate(i);
                v.extend_from_slice(&other[j..]);
            }
            7 if len > 0 => {
                v.truncate(rng.below(len));
            }
            8 if len >= 4 => {
                // an interesting little-endian integer over 4 or 8 bytes (lengths, counts)
                let vals: [u64; 8] = [0, 1, 0xff, 0xffff, 0x7fff_ffff, 0xffff_ffff, u64::MAX, 1 << 40];
                let x = vals[rng.below(vals.len())].to_le_bytes();
                let w = if len >= 8 && rng.below(2) == 0 { 8 } else { 4 };
                let i = rng.below(len - w + 1);
                v[i..i + w].copy_from_slice(&x[..w]);
            }
            9 if len > 0 => {
                // a byte nudged by a little (off-by-one lengths)
                let i = rng.below(len);
                v[i] = v[i].wrapping_add(if rng.below(2) == 0 { 1 } else { 255 });
            }
            10 => replace_number(rng, &mut v),
            _ => {}
        }
        v.truncate(MAX_INPUT);
    }
    v
}

/// Replace a run of digits (a number) in text by one of [`NUMBERS`].
fn replace_number(rng: &mut Rng, v: &mut Vec<u8>) {
    if v.is_empty() {
        return;
    }
    let start = rng.below(v.len());
    let Some(i) = (start..v.len()).chain(0..start).find(|&i| v[i].is_ascii_digit()) else { return };
    let mut a = i;
    while a > 0 && (v[a - 1].is_ascii_digit() || matches!(v[a - 1], b'.' | b'-' | b'e')) {
        a -= 1;
    }
    let mut b = i;
    while b < v.len() && (v[b].is_ascii_digit() || matches!(v[b], b'.' | b'-' | b'e')) {
        b += 1;
    }
    let n = NUMBERS[rng.below(NUMBERS.len())];
    v.splice(a..b, n.bytes());
}

fn finite(s: &Sample) -> Result<(), String> {
    let mag = s.mag_ut.unwrap_or_default();
    if s.time_s.is_finite()
        && s.gyr_dps.iter().all(|x| x.is_finite())
        && s.acc_g.iter().all(|x| x.is_finite())
        && mag.iter().all(|x| x.is_finite())
    {
        Ok(())
    } else {
        Err(format!("non-finite sample {s:?}"))
    }
}

/// Samples of a line reader over `input`; `Ok(None)` when it refuses the input.
fn read_lines(input: &[u8], format: Format, stats: &mut Stats) -> Result<(), String> {
    let Ok(reader) = SampleReader::new(input, format, Units::default()) else { return Ok(()) };
    let mut any = false;
    for r in reader {
        match r {
            Ok(r) => {
                finite(&r.sample)?;
                stats.samples += 1;
                any = true;
            }
            Err(_) => break,
        }
    }
    stats.accepted |= any;
    Ok(())
}

#[derive(Default)]
struct Stats {
    samples: u64,
    accepted: bool,
}

/// Run one input through the target's readers: `Err` for a non-finite
/// sample (a panic unwinds out of here).
fn exercise(target: Target, input: &[u8], stats: &mut Stats) -> Result<(), String> {
    match target {
        Target::Arduino => {
            for line in input.split(|&b| b == b'\n') {
                if ins_serial::arduino::parse_bytes(line).is_ok() {
                    stats.accepted = true;
                }
            }
            read_lines(input, Format::Arduino, stats)?;
            read_lines(input, Format::Record, stats)?;
            read_lines(input, Format::Auto, stats)
        }
        Target::Csv => {
            read_lines(input, Format::Csv, stats)?;
            read_lines(input, Format::Auto, stats)
        }
        Target::Mcap => {
            // the path of `replay` and `ins_py.read`: the chunk sizes are
            // the whole file in memory, as the MCAP reader needs it
            if let Ok(rec) = ins_serial::read_all(input, "fuzz.mcap", Format::Mcap, &Units::default()) {
                stats.accepted = true;
                for r in &rec.records {
                    finite(&r.sample)?;
                    stats.samples += 1;
                }
            }
            Ok(())
        }
        Target::Config => {
            let text = String::from_utf8_lossy(input);
            if let Ok(cfg) = ins_core::Config::from_toml(&text) {
                stats.accepted |= cfg.validate().is_ok();
            }
            if ins_core::calibration_file::CalibrationFile::from_toml(&text).is_ok() {
                stats.accepted = true;
            }
            Ok(())
        }
        Target::Npz => {
            if ins_core::tdnn::TdnnModel::from_npz(std::io::Cursor::new(input)).is_ok() {
                stats.accepted = true;
            }
            Ok(())
        }
    }
}

thread_local! {
    static PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// Keep panic messages for the report instead of printing them.
pub fn quiet_panics() {
    std::panic::set_hook(Box::new(|info| {
        let msg = format!("panic: {info}");
        PANIC.with(|p| *p.borrow_mut() = Some(msg));
    }));
}

/// Check one input: `Err` with what went wrong (a panic, a non-finite
/// sample, longer than `limit`).
pub fn check(target: Target, input: &[u8], limit: Duration) -> Result<(u64, bool, Duration), String> {
    let started = Instant::now();
    let mut stats = Stats::default();
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| exercise(target, input, &mut stats)));
    let took = started.elapsed();
    match r {
        Ok(Ok(())) if took <= limit => Ok((stats.samples, stats.accepted, took)),
        Ok(Ok(())) => Err(format!("took {:.3} s", took.as_secs_f64())),
        Ok(Err(e)) => Err(e),
        Err(_) => Err(PANIC.with(|p| p.borrow_mut().take()).unwrap_or_else(|| "panic".into())),
    }
}

/// The corpus of a target: every file in `dir`.
pub fn load_corpus(dir: &Path) -> std::io::Result<Vec<Vec<u8>>> {
    let mut files: Vec<_> = std::fs::read_dir(dir)?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    let corpus: Vec<Vec<u8>> =
        files.iter().filter(|p| p.is_file()).map(std::fs::read).collect::<Result<_, _>>()?;
    if corpus.is_empty() {
        return Err(std::io::Error::other(format!("{}: empty corpus", dir.display())));
    }
    Ok(corpus)
}

/// Time bound of one input in a release build.
pub const LIMIT: Duration = Duration::from_secs(1);

/// Run `inputs` inputs of `target`: the corpus itself, then mutations of it.
pub fn run_target(target: Target, corpus_dir: &Path, inputs: u64, seed: u64) -> std::io::Result<Report> {
    run_with_limit(target, corpus_dir, inputs, seed, LIMIT)
}

/// [`run_target`] with a time bound per input.
pub fn run_with_limit(
    target: Target,
    corpus_dir: &Path,
    inputs: u64,
    seed: u64,
    limit: Duration,
) -> std::io::Result<Report> {
    let corpus = load_corpus(corpus_dir)?;
    let mut rng = Rng::new(seed ^ (target as u64 + 1).wrapping_mul(0x1234_5678_9abc));
    let started = Instant::now();
    let mut report = Report {
        target,
        inputs: 0,
        accepted: 0,
        samples: 0,
        wall_s: 0.0,
        slowest_s: 0.0,
        failures: Vec::new(),
        failed: 0,
    };
    // a mutated input that was accepted is kept as a base now and then, so
    // that mutations stack (a poor man's feedback)
    let mut kept: Vec<Vec<u8>> = Vec::new();
    let last_input = std::env::var_os("INS_FUZZ_LAST").and_then(|p| std::fs::File::create(p).ok());
    for k in 0..inputs {
        let input = if (k as usize) < corpus.len() {
            corpus[k as usize].clone()
        } else {
            let base = if !kept.is_empty() && rng.below(4) == 0 {
                &kept[rng.below(kept.len())]
            } else {
                &corpus[rng.below(corpus.len())]
            };
            let other = &corpus[rng.below(corpus.len())];
            mutate(&mut rng, target, base, other)
        };
        report.inputs += 1;
        if let Some(last) = &last_input {
            // for the supervisor, should this input abort the process: its
            // index in this run, its length, then the input (one positioned
            // write into a file kept open, in /dev/shm where there is one)
            use std::os::unix::fs::FileExt;
            let head = [k.to_le_bytes(), (input.len() as u64).to_le_bytes()].concat();
            let _ = last.write_all_at(&[&head[..], &input].concat(), 0);
        }
        match check(target, &input, limit) {
            Ok((samples, accepted, took)) => {
                report.samples += samples;
                report.slowest_s = report.slowest_s.max(took.as_secs_f64());
                if accepted {
                    report.accepted += 1;
                    if rng.below(64) == 0 {
                        if kept.len() < 256 {
                            kept.push(input);
                        } else {
                            let i = rng.below(kept.len());
                            kept[i] = input;
                        }
                    }
                }
            }
            Err(what) => {
                report.failed += 1;
                if report.failures.len() < 20 {
                    report.failures.push(Failure { input, what });
                }
            }
        }
    }
    report.wall_s = started.elapsed().as_secs_f64();
    Ok(report)
}
