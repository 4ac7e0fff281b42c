//! Helpers shared by the integration tests of every crate.
//!
//! Tests that need the real recordings in `../shared/data` call
//! [`shared_data`]: where the folder is absent (a user's clone) they skip with a
//! visible message; under `CI=true` its absence is a failure.

use std::path::PathBuf;

/// Root of the repository.
pub fn repo_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The shared data folder, or `None` (after printing a SKIP line) when it is
/// absent outside CI. Panics under `CI=true` when it is absent.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = repo_root().join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{test}: {} is missing, and CI=true requires it", dir.display());
    }
    eprintln!("SKIP {test}: {} not found (clone without ../shared)", dir.display());
    None
}

/// A fresh temporary directory under the system temp dir, removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    /// Create `ins-test-<name>-<pid>-<n>`.
    pub fn new(name: &str) -> std::io::Result<TempDir> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("ins-test-{name}-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        Ok(TempDir(dir))
    }

    /// The directory.
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Read a trajectory CSV written by `ins-cli replay --out` into rows of numbers.
pub fn read_trajectory(path: &std::path::Path) -> std::io::Result<(String, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default().to_string();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap_or(f64::NAN)).collect()).collect();
    Ok((header, rows))
}
