//! Output files appear whole or not at all: written to a temporary file in
//! the target's directory, then renamed over the target.

use std::io::Write;
use std::path::Path;
use tempfile::NamedTempFile;

/// Write `bytes` to `path` atomically, creating the directory if needed.
/// The error message names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_all_atomic(&[(path, bytes)])
}

/// Write each `(path, bytes)` atomically, as [`write_atomic`] does, and
/// together: every file is written and synced before any is renamed into
/// place, so a failure while writing leaves every target as it was, and
/// one sync can flush them all (the others then find nothing left to
/// write). Only a failed rename can leave some files new and the rest old,
/// each of them whole. The error message names the path.
pub fn write_all_atomic(files: &[(&Path, &[u8])]) -> std::io::Result<()> {
    let mut staged = Vec::with_capacity(files.len());
    for &(path, bytes) in files {
        staged.push((path, stage(path, bytes)?));
    }
    for (path, tmp) in &staged {
        tmp.as_file()
            .sync_all()
            .map_err(|e| named(path, e, "write"))?;
    }
    for (path, tmp) in staged {
        tmp.persist(path)
            .map_err(|e| named(path, e.error, "write"))?;
    }
    Ok(())
}

/// `bytes` in a temporary file beside `path`, with the permissions `path`
/// has (or ordinary ones), not yet synced.
fn stage(path: &Path, bytes: &[u8]) -> std::io::Result<NamedTempFile> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| named(path, e, "create its directory"))?;
    let mut tmp =
        NamedTempFile::new_in(dir).map_err(|e| named(path, e, "create a temporary file"))?;
    tmp.write_all(bytes).map_err(|e| named(path, e, "write"))?;
    // A temporary file is private (0600); the result should be an ordinary
    // file like any other the user writes.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path)
            .map(|m| m.permissions().mode() & 0o777)
            .unwrap_or(0o644);
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode))
            .map_err(|e| named(path, e, "set permissions on"))?;
    }
    Ok(tmp)
}

fn named(path: &Path, e: std::io::Error, what: &str) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: cannot {what}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_written_together_replace_their_targets() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.json"), dir.path().join("sub/b.txt"));
        std::fs::write(&a, "old").unwrap();
        write_all_atomic(&[(&a, b"new a"), (&b, b"new b")]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
    }

    #[test]
    fn a_file_that_cannot_be_written_leaves_every_target_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.json");
        std::fs::write(&a, "old").unwrap();
        let blocker = dir.path().join("blocker");
        std::fs::write(&blocker, "x").unwrap();
        let bad = blocker.join("b.txt");
        let e = write_all_atomic(&[(&a, b"new a"), (&bad, b"new b")]).unwrap_err();
        assert!(e.to_string().contains("b.txt"), "{e}");
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        // No temporary file is left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }
}
