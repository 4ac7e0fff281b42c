//! The live source over scripted connections: garbage, losses, reconnects;
//! and the raw recording replayed through the file reader to the same samples.

use super::*;
use crate::{Format, SampleReader};
use std::sync::{Arc, Mutex};

const GOOD: &[u8] = b"-30 1047 -2810 1 -9 6 17 -335 16346";

fn line(ms: u32) -> Vec<u8> {
    format!("{} {ms} 0\r\n", std::str::from_utf8(GOOD).unwrap()).into_bytes()
}

/// What one scripted connection does, read by read.
#[derive(Debug, Clone)]
enum Step {
    Data(Vec<u8>),
    Idle,
    Fail(io::ErrorKind),
    Eof,
}

struct ScriptPort {
    steps: VecDeque<Step>,
}

impl Read for ScriptPort {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        match self.steps.pop_front() {
            None | Some(Step::Idle) => Err(io::Error::new(io::ErrorKind::TimedOut, "idle")),
            Some(Step::Data(d)) => {
                let n = d.len().min(out.len());
                out[..n].copy_from_slice(&d[..n]);
                if n < d.len() {
                    self.steps.push_front(Step::Data(d[n..].to_vec()));
                }
                Ok(n)
            }
            Some(Step::Fail(kind)) => Err(io::Error::new(kind, "cable pulled")),
            Some(Step::Eof) => Ok(0),
        }
    }
}

/// Connections in order; `None` is a failed attempt (port absent).
struct ScriptConnect {
    connections: Arc<Mutex<VecDeque<Option<Vec<Step>>>>>,
}

impl Connect for ScriptConnect {
    type Port = ScriptPort;
    fn connect(&mut self) -> io::Result<ScriptPort> {
        match self.connections.lock().unwrap().pop_front() {
            Some(Some(steps)) => Ok(ScriptPort { steps: steps.into() }),
            _ => Err(io::Error::new(io::ErrorKind::NotFound, "no such port")),
        }
    }
    fn name(&self) -> String {
        "/dev/script".into()
    }
}

fn source(connections: Vec<Option<Vec<Step>>>) -> LiveSource<ScriptConnect> {
    let connect = ScriptConnect { connections: Arc::new(Mutex::new(connections.into())) };
    LiveSource::new(connect, Units::default(), Clock::start())
        .unwrap()
        .with_backoff(Backoff { initial: Duration::from_millis(1), max: Duration::from_millis(4) })
}

/// Poll until `polls` polls have passed, collecting inputs.
fn run(src: &mut LiveSource<ScriptConnect>, polls: usize) -> Vec<Input<LiveEvent>> {
    let mut out = Vec::new();
    for _ in 0..polls {
        src.poll(Duration::from_millis(1), &mut |i| out.push(i));
    }
    out
}

fn samples(inputs: &[Input<LiveEvent>]) -> Vec<Sample> {
    inputs
        .iter()
        .filter_map(|i| match i {
            Input::Sample { sample, .. } => Some(*sample),
            _ => None,
        })
        .collect()
}

#[test]
fn garbage_of_every_kind_is_counted_and_every_good_line_delivered() {
    let mut stream = Vec::new();
    let mut good = 0;
    let mut ms = 1000;
    let mut push_good = |stream: &mut Vec<u8>, good: &mut u32| {
        stream.extend(line(ms));
        ms += 12;
        *good += 1;
    };
    push_good(&mut stream, &mut good);
    stream.extend(b"1 2 3 4\r\n"); // field_count
    push_good(&mut stream, &mut good);
    stream.extend(b"\xff\xfe\x00 noise\r\n"); // not_utf8
    push_good(&mut stream, &mut good);
    stream.extend(vec![b'7'; 5000]); // too_long
    stream.extend(b"\r\n");
    push_good(&mut stream, &mut good);
    stream.extend(b"1 2 3 4 5 6 7 8 99999 10 0\r\n"); // out_of_range
    stream.extend(b"1 2 3 4 5 6 7 8 x 10 0\r\n"); // not_integer
    stream.extend(b"\r\n"); // empty
    push_good(&mut stream, &mut good);
    // chunk it badly: 7-byte reads
    let steps: Vec<Step> = stream.chunks(7).map(|c| Step::Data(c.to_vec())).collect();
    let n_steps = steps.len();
    let mut src = source(vec![Some(steps)]);
    src.connect_now().unwrap();
    let inputs = run(&mut src, n_steps + 5);
    let s = samples(&inputs);
    assert_eq!(s.len() as u32, good);
    assert!(s.iter().all(|x| x.acc_g.z > 0.9), "no good line merged with garbage");
    let st = src.stats();
    for reason in ["field_count", "not_utf8", "too_long", "out_of_range", "not_integer", "empty"] {
        assert_eq!(st.rejected.get(reason), 1, "{reason}: {}", st.rejected);
    }
    assert_eq!(st.rejected.total(), 6);
    assert_eq!(st.samples, u64::from(good));
    assert_eq!(st.lines, u64::from(good) + 6);
    assert!(matches!(inputs[0], Input::Other { meta: LiveEvent::Connected { .. } }));
}

#[test]
fn loss_partial_line_backoff_and_resume() {
    let mut first = Vec::new();
    for k in 0..10 {
        first.extend(line(5000 + 12 * k));
    }
    first.extend(b"-30 1047 -28"); // cut by the loss
    let second: Vec<u8> = (0..10).flat_map(|k| line(100 + 12 * k)).collect(); // the device rebooted
    let mut src = source(vec![
        Some(vec![Step::Data(first), Step::Idle, Step::Fail(io::ErrorKind::BrokenPipe)]),
        None,
        None,
        Some(vec![Step::Data(second), Step::Eof]),
        None,
    ]);
    src.connect_now().unwrap();
    let mut inputs = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while samples(&inputs).len() < 20 && Instant::now() < deadline {
        inputs.extend(run(&mut src, 1));
    }
    let s = samples(&inputs);
    assert_eq!(s.len(), 20);
    // times never go backwards across the reconnect, though millis restarted at 100
    assert!(
        s.windows(2).all(|w| w[1].time_s > w[0].time_s),
        "{:?}",
        s.iter().map(|x| x.time_s).collect::<Vec<_>>()
    );
    let kinds: Vec<&str> = inputs
        .iter()
        .map(|i| match i {
            Input::Sample { .. } => "s",
            Input::Gap { .. } => "gap",
            Input::Other { meta: LiveEvent::Partial { len: 12, .. } } => "partial",
            Input::Other { meta: LiveEvent::Connected { .. } } => "connected",
            Input::Other { .. } => "other",
        })
        .filter(|k| *k != "s")
        .collect();
    assert_eq!(kinds, ["connected", "partial", "gap", "connected"]);
    let st = src.stats();
    assert_eq!((st.connects, st.losses, st.failed_attempts), (2, 1, 2));
    assert_eq!(st.rejected.get(PARTIAL), 1);
    let lost = inputs.iter().find_map(|i| match i {
        Input::Gap { meta: LiveEvent::Lost { reason, .. } } => {
            Some(String::from_utf8_lossy(reason.as_bytes()).into_owned())
        }
        _ => None,
    });
    assert_eq!(lost.as_deref(), Some("read error: cable pulled"));
    // the end of stream is a second loss
    inputs = run(&mut src, 3);
    assert!(inputs.iter().any(|i| matches!(i, Input::Gap { .. })));
    assert_eq!(src.stats().losses, 2);
    assert!(!src.stats().connected);
}

#[test]
fn a_raw_recording_replays_to_the_same_samples_and_marks() {
    let mut stream = Vec::new();
    for k in 0..40 {
        stream.extend(line(7000 + 11 * k));
        if k == 20 {
            stream.extend(b"garbage\r\n");
            stream.extend(vec![b'1'; 300]);
            stream.extend(b"\n");
        }
    }
    stream.extend(b"1 2 3");
    let after: Vec<u8> = (0..30).flat_map(|k| line(50 + 12 * k)).collect();
    let mut src = source(vec![
        Some(stream.chunks(13).map(|c| Step::Data(c.to_vec())).chain([Step::Eof]).collect()),
        Some(after.chunks(64).map(|c| Step::Data(c.to_vec())).collect()),
    ]);
    src.connect_now().unwrap();
    let mut inputs = Vec::new();
    for _ in 0..400 {
        inputs.extend(run(&mut src, 1));
        if samples(&inputs).len() == 70 {
            break;
        }
    }
    // record what the recorder would see, with a command in the middle
    let mut w = RawLogWriter::new(Vec::new(), "/dev/script", Some(115_200), 0).unwrap();
    for (k, i) in inputs.iter().enumerate() {
        if k == 50 {
            w.write(&Entry::Recalibrate { host_ns: 1 }).unwrap();
        }
        let meta = match i {
            Input::Sample { meta, .. } | Input::Gap { meta } | Input::Other { meta } => meta,
        };
        w.write(&meta.entry()).unwrap();
    }
    let bytes = w.finish().unwrap();
    let mut reader = SampleReader::new(&bytes[..], Format::Auto, Units::default()).unwrap();
    assert_eq!(reader.format(), Format::Record);
    let records: Vec<_> = reader.by_ref().collect::<Result<_, _>>().unwrap();
    let live = samples(&inputs);
    assert_eq!(records.len(), live.len());
    for (r, s) in records.iter().zip(&live) {
        assert_eq!(r.sample, *s, "bit for bit");
    }
    let gaps: Vec<usize> = records.iter().enumerate().filter(|(_, r)| r.marks.gap).map(|(k, _)| k).collect();
    assert_eq!(gaps, [40], "the gap mark sits on the first sample after the loss");
    assert_eq!(records.iter().filter(|r| r.marks.recalibrate).count(), 1);
    assert_eq!(reader.counts(), &src.stats().rejected, "the same rejections by reason");
}

#[test]
fn monitor_sees_gaps_duplicates_and_rate_changes() {
    let mut m = StreamMonitor::new();
    let mut t = 0.0;
    let mut host = 0u64;
    let mut notices = Vec::new();
    let mut step = |m: &mut StreamMonitor, dt: f64| {
        t += dt;
        host += (dt.max(0.0) * 1e9) as u64;
        m.observe(t, host)
    };
    for _ in 0..200 {
        notices.extend(step(&mut m, 0.01));
    }
    assert!(notices.is_empty());
    assert!((m.device_rate_hz() - 100.0).abs() < 0.5);
    assert!((m.sps() - 100.0).abs() < 2.0, "{}", m.sps());
    notices.extend(step(&mut m, 0.5));
    notices.extend(step(&mut m, 0.0));
    for _ in 0..200 {
        notices.extend(step(&mut m, 0.02));
    }
    assert!(matches!(notices[0], Notice::Gap { length_s, .. } if (length_s - 0.5).abs() < 1e-9));
    assert!(matches!(notices[1], Notice::Duplicate { .. }));
    assert!(
        notices.iter().any(|n| matches!(n, Notice::RateChange { to_hz, .. } if (to_hz - 50.0).abs() < 1.0)),
        "{notices:?}"
    );
    assert_eq!((m.gaps, m.duplicates, m.rate_changes), (1, 1, 1));
    assert!(notices[0].to_string().starts_with("gap of 500 ms"));
}

#[test]
fn monitor_re_anchors_a_clock_restart() {
    let mut m = StreamMonitor::new();
    let mut host = 0u64;
    let mut notices = Vec::new();
    for k in 0..200 {
        host += 10_000_000;
        notices.extend(m.observe(50.0 + f64::from(k) * 0.01, host));
    }
    // the board resets: its clock starts from zero again
    for k in 0..200 {
        host += 10_000_000;
        notices.extend(m.observe(f64::from(k) * 0.01, host));
    }
    assert_eq!(notices.len(), 1, "{notices:?}");
    assert!(matches!(notices[0], Notice::ClockRestart { jump_s, .. } if (jump_s + 51.99).abs() < 1e-9));
    assert!(
        notices[0].to_string().starts_with("device clock restarted (jumped -51.990 s)"),
        "{}",
        notices[0]
    );
    assert_eq!((m.clock_restarts, m.duplicates, m.gaps), (1, 0, 0));
}

#[test]
fn decoder_segments_follow_the_host_clock() {
    let mut d = LineDecoder::new(Units::default());
    let (a, _) = d.decode(&line(1000), 0).unwrap();
    let (b, _) = d.decode(&line(1010), 10_000_000).unwrap();
    assert_eq!((a.time_s, b.time_s), (0.0, 0.01));
    d.interrupt();
    // 2 s later on the host, the device rebooted (millis 5)
    let (c, _) = d.decode(&line(5), 2_010_000_000).unwrap();
    let (e, _) = d.decode(&line(15), 2_020_000_000).unwrap();
    assert!((c.time_s - 2.01).abs() < 1e-9);
    assert!((e.time_s - 2.02).abs() < 1e-9);
    assert!(d.decode(b"1 2", 0).is_err());
}
