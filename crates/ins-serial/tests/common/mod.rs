//! Helpers shared by the integration tests.

use std::path::PathBuf;

/// The shared recordings (`../shared/data` relative to the repository root).
///
/// Returns `None` after printing `SKIP: ...` when the directory is absent, so a
/// checkout without the data still passes; panics instead when `CI=true`, so CI
/// cannot silently skip the real-data tests.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "{test}: CI=true but the shared data directory {} is missing",
            dir.display()
        );
    }
    eprintln!(
        "SKIP: {test}: shared data directory {} not found",
        dir.display()
    );
    None
}
