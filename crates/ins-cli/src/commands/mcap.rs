//! `ins-cli mcap`: tools for MCAP files; `mcap recover IN OUT` rewrites a
//! file cut short (a run killed, a power cut) into a complete one.
//!
//! A killed logger leaves its header, its metadata and every completed chunk
//! (each written whole and flushed, docs/mcap.md), then at most one
//! unfinished record, and no summary: `ins-cli replay` and linear readers
//! read it, but indexed readers (the Python `mcap` reader's default, Foxglove
//! when seeking) want the summary and the footer. `recover` reads every whole
//! record and writes them again with the `mcap` crate: the same messages
//! (channels, log and publish times, sequence numbers, payloads), the
//! metadata, chunks of the same compression, message and chunk indexes, a
//! summary with statistics, the footer.

use anyhow::{Context, bail};
use ins_serial::mcap::{is_mcap, readable_prefix, truncation};
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `ins-cli mcap`.
#[derive(Debug, clap::Args)]
pub struct McapArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: McapCommand,
}

/// `ins-cli mcap` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum McapCommand {
    /// Rewrite an MCAP file cut short (no summary, an unfinished last record)
    /// as a complete file with summary and indexes, which every reader reads
    /// with its default options. A complete input is rewritten alike.
    Recover {
        /// The file to recover (read only).
        input: PathBuf,
        /// The complete file to write (must not be the input).
        output: PathBuf,
    },
}

/// What [`recover`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recovered {
    /// Messages written, per topic.
    pub messages: BTreeMap<String, u64>,
    /// Chunks read from the input.
    pub chunks_read: u64,
    /// Metadata records carried over.
    pub metadata: u64,
    /// Bytes of the input after its last whole record (0 for a whole file).
    pub cut_bytes: u64,
    /// Why the input was not complete (`None`: it was).
    pub truncation: Option<String>,
    /// A record that could not be read (a corrupt chunk): the rest was left out.
    pub error: Option<String>,
}

impl Recovered {
    /// Messages in all.
    pub fn total(&self) -> u64 {
        self.messages.values().sum()
    }
}

/// Read the whole records of the MCAP file in `bytes` and write them as a
/// complete file to `out`.
pub fn recover<W: Write + std::io::Seek>(bytes: &[u8], out: W) -> anyhow::Result<Recovered> {
    if !is_mcap(bytes) {
        bail!("not an MCAP file (the magic bytes are missing)");
    }
    let cut = truncation(bytes);
    let prefix = readable_prefix(bytes);
    let mut done = Recovered {
        cut_bytes: cut.as_ref().map_or(0, |c| c.cut_bytes()),
        truncation: cut.map(|c| c.reason),
        ..Default::default()
    };
    // the header, the chunks' compression and the metadata from the records
    let options = ::mcap::read::Options::IgnoreEndMagic.into();
    let (mut profile, mut library, mut compression) = (String::new(), String::new(), None);
    let mut metadata = Vec::new();
    for record in ::mcap::read::LinearReader::new_with_options(prefix, options)? {
        match record {
            Ok(::mcap::records::Record::Header(h)) => (profile, library) = (h.profile, h.library),
            Ok(::mcap::records::Record::Metadata(m)) => metadata.push(m),
            Ok(::mcap::records::Record::Chunk { header, .. }) => {
                done.chunks_read += 1;
                compression.get_or_insert(header.compression);
            }
            Ok(_) => {}
            Err(_) => break, // the message pass below reports it
        }
    }
    let compression = match compression.as_deref() {
        Some("zstd") => Some(::mcap::Compression::Zstd),
        Some("") => None,
        _ => Some(::mcap::Compression::Lz4),
    };
    let library = if library.is_empty() {
        "recovered by ins-cli mcap recover".to_string()
    } else {
        format!("{library}; recovered by ins-cli mcap recover")
    };
    let mut w = ::mcap::WriteOptions::new()
        .compression(compression)
        .compression_threads(0)
        .profile(profile)
        .library(library)
        .create(out)?;
    for m in &metadata {
        w.write_metadata(m)?;
        done.metadata += 1;
    }
    for m in ::mcap::MessageStream::new_with_options(prefix, options)? {
        match m {
            Ok(m) => {
                w.write(&m)?;
                *done.messages.entry(m.channel.topic.clone()).or_default() += 1;
            }
            Err(e) => {
                done.error = Some(e.to_string());
                break;
            }
        }
    }
    w.finish()?;
    w.into_inner().flush()?;
    Ok(done)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Run the command.
pub fn run(args: McapArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        McapCommand::Recover { input, output } => {
            if same_file(&input, &output) {
                bail!(
                    "{}: the output must not be the input (write the recovered file beside it)",
                    output.display()
                );
            }
            let bytes = std::fs::read(&input).with_context(|| format!("cannot read {}", input.display()))?;
            let file = std::fs::File::create(&output)
                .with_context(|| format!("cannot create {}", output.display()))?;
            let done = recover(&bytes, BufWriter::new(file))
                .with_context(|| format!("cannot recover {}", input.display()))?;
            let state = match &done.truncation {
                Some(why) => {
                    format!("cut short ({why}; {} bytes of an unfinished record left out)", done.cut_bytes)
                }
                None => "complete".to_string(),
            };
            outln!("{}: {state}", input.display());
            if let Some(e) = &done.error {
                outln!("  unreadable after message {}: {e}; the rest is left out", done.total());
            }
            outln!(
                "{}: {} messages from {} chunks, {} metadata records; summary and indexes written",
                output.display(),
                done.total(),
                done.chunks_read,
                done.metadata
            );
            for (topic, n) in &done.messages {
                outln!("  {topic}: {n}");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn file(messages: u64) -> Vec<u8> {
        let mut w = ::mcap::WriteOptions::new()
            .disable_seeking(true)
            .chunk_size(Some(2000))
            .profile("x")
            .create(Cursor::new(Vec::new()))
            .unwrap();
        let sid = w.add_schema("s", "jsonschema", b"{}").unwrap();
        let ch = w.add_channel(sid, "/a", "json", &BTreeMap::new()).unwrap();
        let md = BTreeMap::from([("k".to_string(), "v".to_string())]);
        w.write_metadata(&::mcap::records::Metadata { name: "ins".into(), metadata: md }).unwrap();
        for k in 0..messages {
            let header = ::mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k as u32,
                log_time: k,
                publish_time: k,
            };
            w.write_to_known_channel(&header, format!("{{\"k\": {k}}}").as_bytes()).unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    #[test]
    fn a_cut_file_becomes_a_complete_one_with_every_whole_chunk() {
        let whole = file(500);
        let summary = ::mcap::Summary::read(&whole).unwrap().unwrap();
        let chunk = &summary.chunk_indexes[3];
        let end = (chunk.chunk_start_offset + chunk.chunk_length) as usize;
        // cut inside the fifth chunk: the first four chunks' messages survive
        let options = ::mcap::read::Options::IgnoreEndMagic.into();
        let before = ::mcap::MessageStream::new_with_options(&whole[..end], options)
            .unwrap()
            .map_while(Result::ok)
            .count() as u64;
        assert!(before > 50 && before < 400, "{before}");
        let cut = &whole[..end + 200];
        let mut out = Cursor::new(Vec::new());
        let done = recover(cut, &mut out).unwrap();
        assert_eq!(done.total(), before);
        assert_eq!(done.metadata, 1);
        assert!(done.truncation.is_some() && done.cut_bytes > 0 && done.error.is_none(), "{done:?}");
        let fixed = out.into_inner();
        let s = ::mcap::Summary::read(&fixed).unwrap().expect("a summary");
        assert_eq!(s.stats.as_ref().unwrap().message_count, before);
        let seqs: Vec<u32> =
            ::mcap::MessageStream::new(&fixed).unwrap().map(|m| m.unwrap().sequence).collect();
        assert_eq!(seqs, (0..before as u32).collect::<Vec<_>>());
        assert!(fixed.ends_with(ins_serial::mcap::MAGIC));
        // a whole file is rewritten with every message
        let done = recover(&whole, Cursor::new(Vec::new())).unwrap();
        assert_eq!((done.total(), done.truncation, done.cut_bytes), (500, None, 0));
        assert!(recover(b"not mcap", Cursor::new(Vec::new())).is_err());
    }
}
