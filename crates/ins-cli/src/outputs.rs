//! Output files of the commands: refuse to write over the input or to give two
//! outputs the same file, and write so that no error is lost (every write, the
//! final flush and the sync are checked, and each error names its file).
//!
//! Two paths name the same file when their canonical parent folders and their
//! file names agree (the file need not exist yet), or when both exist and are
//! the same file (a link). Existing files that are not regular files
//! (`/dev/null`, `/dev/stdout`, a pipe) are exempt: writing one twice is
//! harmless or intended.

use anyhow::{Context, bail};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The identity of a path for comparisons; `None` for an existing file that
/// is not a regular file.
fn identity(p: &Path) -> Option<PathBuf> {
    match std::fs::metadata(p) {
        Ok(m) if !m.is_file() => return None,
        Ok(_) => {
            if let Ok(c) = p.canonicalize() {
                return Some(c);
            }
        }
        Err(_) => {}
    }
    let name = p.file_name()?;
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let parent = parent.canonicalize().unwrap_or_else(|_| parent.to_path_buf());
    Some(parent.join(name))
}

/// Refuse, before anything is written, an output that is the input file or
/// two outputs that are the same file. `outputs` pairs each path with the
/// option that named it (`--out`, `--summary`, ...).
pub fn check_distinct(input: Option<&Path>, outputs: &[(&str, &Path)]) -> anyhow::Result<()> {
    let input_id = input.and_then(identity);
    let mut seen: Vec<(&str, &Path, PathBuf)> = Vec::new();
    for &(option, path) in outputs {
        let Some(id) = identity(path) else { continue };
        if let (Some(input), Some(in_id)) = (input, &input_id)
            && *in_id == id
        {
            bail!("{option} {} is the input {}: refusing to overwrite it", path.display(), input.display());
        }
        if let Some((other, other_path, _)) = seen.iter().find(|(_, _, s)| *s == id) {
            bail!(
                "{option} {} and {other} {} are the same file: give each output its own",
                path.display(),
                other_path.display()
            );
        }
        seen.push((option, path, id));
    }
    Ok(())
}

/// A buffered output file that remembers its path for its errors.
pub struct OutFile {
    path: PathBuf,
    out: BufWriter<File>,
}

impl OutFile {
    /// Create (truncate) `path`.
    pub fn create(path: &Path) -> anyhow::Result<OutFile> {
        let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        Ok(OutFile { path: path.to_path_buf(), out: BufWriter::with_capacity(64 * 1024, file) })
    }

    /// The path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flush the buffer and sync the file (regular files; devices and pipes
    /// cannot be synced), so that a full disk or a failed device is an error
    /// naming the file instead of a silently short file.
    pub fn finish(self) -> anyhow::Result<()> {
        let path = self.path;
        let file = self.out.into_inner().map_err(|e| e.into_error()).with_context(|| cannot_write(&path))?;
        if file.metadata().is_ok_and(|m| m.is_file()) {
            file.sync_data().with_context(|| cannot_write(&path))?;
        }
        Ok(())
    }
}

impl Write for OutFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.out.write_all(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// `cannot write PATH`.
pub fn cannot_write(path: &Path) -> String {
    format!("cannot write {}", path.display())
}

/// Write `bytes` to `path` through an [`OutFile`] (checked to the end).
pub fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let mut f = OutFile::create(path)?;
    f.write_all(bytes).with_context(|| cannot_write(path))?;
    f.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_files_are_refused_and_devices_are_exempt() {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("a.csv");
        std::fs::write(&input, "x").unwrap();
        let e = check_distinct(Some(&input), &[("--out", &input)]).unwrap_err();
        assert!(e.to_string().contains("is the input"), "{e}");
        // the same file by another spelling, not yet existing
        let x = d.path().join("x.csv");
        let x2 = d.path().join(".").join("x.csv");
        let e = check_distinct(Some(&input), &[("--out", &x), ("--summary", &x2)]).unwrap_err();
        assert!(e.to_string().contains("--summary") && e.to_string().contains("--out"), "{e}");
        // a link to the input
        let link = d.path().join("link.csv");
        std::os::unix::fs::symlink(&input, &link).unwrap();
        assert!(check_distinct(Some(&input), &[("--mcap", &link)]).is_err());
        // distinct files, and a device twice
        let y = d.path().join("y.json");
        let null = Path::new("/dev/null");
        check_distinct(Some(&input), &[("--out", &x), ("--summary", &y), ("--mcap", null), ("--rrd", null)])
            .unwrap();
    }

    #[test]
    fn a_full_device_is_an_error_naming_it() {
        let mut f = OutFile::create(Path::new("/dev/full")).unwrap();
        // buffered: the write succeeds, the finish must not
        f.write_all(b"{}").unwrap();
        let e = f.finish().unwrap_err();
        assert!(format!("{e:#}").contains("/dev/full"), "{e:#}");
    }
}
