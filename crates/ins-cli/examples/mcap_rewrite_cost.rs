//! What the `mcap` crate's writer costs for the messages of a real file: the
//! messages of FILE (a `replay --mcap` recording) are read into memory and
//! written again with the crate's `Writer` under several `WriteOptions`,
//! measuring the writer thread's CPU time, the whole process's (all threads,
//! so a zstd worker thread counts too) and the wall time. The writer thread of `--mcap` does
//! exactly this work (docs/mcap.md, "The `mcap` crate's writer is the floor").
//!
//! ```sh
//! ins-cli replay ../shared/data/xio_long_walk.csv --mcap x.mcap
//! cargo run --release -p ins-cli --example mcap_rewrite_cost -- x.mcap [ROUNDS]
//! ONLY=none KEEP=2 cargo run ...        # one variant; only channel id 2 (/imu)
//! GROUP=8 GROUP_CH=1 cargo run ...      # /ins/input 8 samples per message
//! ```
//!
//! Channel ids are printed first. Medians over ROUNDS (default 20) rounds of
//! the variants interleaved; the writer thread's CPU time has nanosecond
//! resolution, the process's (which includes zstd worker threads) clock ticks,
//! so its mean is printed.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use std::collections::BTreeMap;
use std::io::Cursor;
use std::time::Instant;

/// CPU time of this thread, s (Linux; nanosecond resolution).
fn thread_cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse::<f64>().unwrap() * 1e-9
}

/// CPU time of the process, all threads, s (Linux; clock-tick resolution).
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    // utime, stime: fields 14 and 15 (1-based), i.e. 11 and 12 after the name
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / 100.0
}

struct Msg {
    channel: u16,
    sequence: u32,
    log_time: u64,
    data: Vec<u8>,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("FILE");
    let rounds: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(20);
    let bytes = std::fs::read(path).unwrap();
    let mut channels = BTreeMap::new();
    let mut msgs: Vec<Msg> = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let s = m.channel.schema.as_ref().unwrap();
        channels.insert(
            m.channel.id,
            (
                m.channel.topic.clone(),
                s.name.clone(),
                s.encoding.clone(),
                s.data.to_vec(),
                m.channel.message_encoding.clone(),
            ),
        );
        msgs.push(Msg {
            channel: m.channel.id,
            sequence: m.sequence,
            log_time: m.log_time,
            data: m.data.to_vec(),
        });
    }
    // KEEP=1,2: only the messages of these channel ids (what a channel costs)
    if let Ok(keep) = std::env::var("KEEP") {
        let keep: Vec<u16> = keep.split(',').map(|c| c.parse().unwrap()).collect();
        msgs.retain(|m| keep.contains(&m.channel));
        channels.retain(|id, _| keep.contains(id));
    }
    // GROUP=N: consecutive messages of channel GROUP_CH (a channel id) merged
    // N at a time (their payloads concatenated): what fewer, larger records save
    if let (Ok(n), Ok(ch)) = (std::env::var("GROUP"), std::env::var("GROUP_CH")) {
        let (n, ch): (usize, u16) = (n.parse().unwrap(), ch.parse().unwrap());
        let mut out: Vec<Msg> = Vec::new();
        let mut open: Option<(Msg, usize)> = None;
        for m in msgs {
            if m.channel != ch {
                out.push(m);
                continue;
            }
            open = match open.take() {
                Some((mut g, k)) if k < n => {
                    g.data.extend_from_slice(&m.data);
                    Some((g, k + 1))
                }
                Some((g, _)) => {
                    out.push(g);
                    Some((m, 1))
                }
                None => Some((m, 1)),
            };
        }
        out.extend(open.map(|g| g.0));
        msgs = out;
    }
    let payload: usize = msgs.iter().map(|m| m.data.len()).sum();
    for (id, c) in &channels {
        println!("  channel {id}: {}", c.0);
    }
    println!(
        "{path}: {} messages, {:.2} MB payload, {} channels",
        msgs.len(),
        payload as f64 / 1e6,
        channels.len()
    );
    type Opt = fn() -> mcap::WriteOptions;
    let variants: Vec<(&str, Opt)> = vec![
        ("lz4 (now)", || {
            mcap::WriteOptions::new().compression(Some(mcap::Compression::Lz4)).compression_level(0)
        }),
        ("none", || mcap::WriteOptions::new().compression(None)),
        ("zstd1 t0", || {
            mcap::WriteOptions::new()
                .compression(Some(mcap::Compression::Zstd))
                .compression_level(1)
                .compression_threads(0)
        }),
        ("zstd1 t1", || {
            mcap::WriteOptions::new()
                .compression(Some(mcap::Compression::Zstd))
                .compression_level(1)
                .compression_threads(1)
        }),
        ("zstd1 t2", || {
            mcap::WriteOptions::new()
                .compression(Some(mcap::Compression::Zstd))
                .compression_level(1)
                .compression_threads(2)
        }),
        ("lz4 4MiB", || {
            mcap::WriteOptions::new().compression(Some(mcap::Compression::Lz4)).chunk_size(Some(4 << 20))
        }),
        ("lz4 nobuf", || {
            mcap::WriteOptions::new().compression(Some(mcap::Compression::Lz4)).disable_seeking(true)
        }),
    ];
    let only = std::env::var("ONLY").ok();
    // per variant: process CPU, writer thread CPU, wall (s), file size
    type Runs = (Vec<f64>, Vec<f64>, Vec<f64>, usize);
    let mut results: BTreeMap<&str, Runs> = BTreeMap::new();
    for _ in 0..rounds {
        for (name, opt) in &variants {
            if only.as_deref().is_some_and(|o| o != *name) {
                continue;
            }
            let (c0, t0, w0) = (cpu(), thread_cpu(), Instant::now());
            let mut w = opt().profile("").create(Cursor::new(Vec::with_capacity(32 << 20))).unwrap();
            let mut ids = BTreeMap::new();
            for (id, (topic, sname, senc, sdata, menc)) in &channels {
                let sid = w.add_schema(sname, senc, sdata).unwrap();
                ids.insert(*id, w.add_channel(sid, topic, menc, &BTreeMap::new()).unwrap());
            }
            for m in &msgs {
                let h = mcap::records::MessageHeader {
                    channel_id: ids[&m.channel],
                    sequence: m.sequence,
                    log_time: m.log_time,
                    publish_time: m.log_time,
                };
                w.write_to_known_channel(&h, &m.data).unwrap();
            }
            w.finish().unwrap();
            let size = w.into_inner().into_inner().len();
            let e = results.entry(name).or_default();
            e.0.push(cpu() - c0);
            e.1.push(thread_cpu() - t0);
            e.2.push(w0.elapsed().as_secs_f64());
            e.3 = size;
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for (name, _) in &variants {
        if let Some((c, t, w, size)) = results.get_mut(name) {
            // the process CPU in clock ticks: the mean, not the median
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            println!(
                "{name:10} writer thread CPU {:6.1} ms  process CPU {:6.1} ms  wall {:6.1} ms  {:6.2} MB",
                med(t) * 1e3,
                mean * 1e3,
                med(w) * 1e3,
                *size as f64 / 1e6
            );
        }
    }
}
