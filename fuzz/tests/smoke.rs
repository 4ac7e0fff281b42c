//! The CI smoke pass of the fuzzer: a few thousand inputs per target in the
//! debug build (the long run: `cargo run --release -p ins-fuzz -- --target all
//! --inputs 10000000`, docs/reliability.md).

use ins_fuzz::{Target, quiet_panics, run_with_limit};
use std::path::Path;
use std::time::Duration;

#[test]
fn every_target_survives_a_smoke_pass() {
    quiet_panics();
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let mut failures = Vec::new();
    for t in Target::ALL {
        let n = match t {
            // slower per input (each decompresses its chunks twice)
            Target::Mcap => 300,
            Target::Npz => 1_500,
            Target::Arduino | Target::Csv | Target::Config => 3_000,
        };
        let r = run_with_limit(t, &corpus.join(t.name()), n, 7, Duration::from_secs(10)).expect("corpus");
        eprintln!("{r}");
        assert_eq!(r.inputs, n);
        assert!(r.accepted > 0, "{}: no input accepted, the corpus is not valid", t.name());
        if r.failed > 0 {
            failures.push(r.to_string());
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Found by this fuzzer: mcap 0.26 reserves the length a record inside a
/// chunk claims (`sans_io/linear_reader.rs`, `decompress_inner` ->
/// `reserve_exact`) without bounding it, so one corrupt length aborted the
/// process ("memory allocation of 7883832622689026068 bytes failed").
/// `ins_serial::mcap::read_mcap` now checks every chunk before the crate reads
/// it; the reproducer is `fuzz/crashes/mcap-record-length-abort.mcap`.
#[test]
fn mcap_mutations_do_not_abort() {
    quiet_panics();
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/mcap");
    let r = run_with_limit(Target::Mcap, &corpus, 2_000, 7, Duration::from_secs(10)).expect("corpus");
    assert_eq!(r.failed, 0, "{r}");
}
