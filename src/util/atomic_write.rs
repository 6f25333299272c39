//! Output files appear whole, and a set of them all at once, or not at all.
//!
//! An [`OutputSet`] is staged in a private directory beside its targets
//! (same file system, so renames are atomic), synced, then renamed into
//! place. The old files are moved aside first, so a rename that fails part
//! way puts every old file back: the directory holds either the complete
//! old set or the complete new one. SIGINT, SIGTERM and SIGHUP that arrive
//! while a set is written are held until it is done (or rolled back) and
//! then take their usual effect, so an interrupted command leaves no
//! staging files either. Only SIGKILL or a power cut can interrupt it.
//!
//! For tests, the environment variable `DHOLE_FAULT_WRITE=NAME` makes
//! writing the staged copy of any target whose file name is NAME fail, and
//! `DHOLE_FAULT_RENAME=NAME` makes moving it into place fail.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Prefix of the staging directory created beside the targets.
const STAGING_PREFIX: &str = ".dhole-staging-";

/// Write `bytes` to `path` atomically, creating the directory if needed.
/// The error message names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_all_atomic(&[(path, bytes)])
}

/// Write each `(path, bytes)` as one [`OutputSet`]: either every target is
/// replaced or none is. The error message names the path.
pub fn write_all_atomic(files: &[(&Path, &[u8])]) -> std::io::Result<()> {
    let mut set = OutputSet::new();
    for &(path, bytes) in files {
        set.add(path, bytes.to_vec());
    }
    set.commit()
}

/// Write `files` and remove `stale` as one [`OutputSet`].
pub fn write_output_set(files: &[(&Path, &[u8])], stale: &[PathBuf]) -> std::io::Result<()> {
    let mut set = OutputSet::new();
    for &(path, bytes) in files {
        set.add(path, bytes.to_vec());
    }
    for p in stale {
        set.remove(p);
    }
    set.commit()
}

/// Files to replace (and stale files to remove) together.
#[derive(Debug, Default)]
pub struct OutputSet {
    files: Vec<(PathBuf, Vec<u8>)>,
    removals: Vec<PathBuf>,
}

/// One step of a commit, undone in reverse order on failure.
enum Done {
    /// `target` was moved to `backup`.
    MovedAside { target: PathBuf, backup: PathBuf },
    /// A new file now stands at `target`.
    Placed { target: PathBuf },
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Replace `path` with `bytes` when the set is committed.
    pub fn add(&mut self, path: impl Into<PathBuf>, bytes: Vec<u8>) -> &mut Self {
        self.files.push((path.into(), bytes));
        self
    }

    /// Remove `path` (if it exists) when the set is committed: a stale
    /// output that the new set does not replace.
    pub fn remove(&mut self, path: impl Into<PathBuf>) -> &mut Self {
        self.removals.push(path.into());
        self
    }

    /// Stage, sync and move every file into place, or leave every target
    /// as it was. Errors name the path.
    pub fn commit(&self) -> std::io::Result<()> {
        let _held = signals::Hold::new();
        let mut stages: Vec<(PathBuf, tempfile::TempDir)> = Vec::new();
        let mut staged = Vec::with_capacity(self.files.len());
        for (i, (path, bytes)) in self.files.iter().enumerate() {
            let dir = parent_of(path);
            if path.is_dir() {
                return Err(named(
                    path,
                    std::io::Error::new(std::io::ErrorKind::IsADirectory, "it is a directory"),
                    "write",
                ));
            }
            let stage = stage_dir(&mut stages, &dir, path)?;
            let tmp = stage.join(format!("new-{i}"));
            write_staged(path, &tmp, bytes)?;
            staged.push(tmp);
        }
        for path in &self.removals {
            if path.exists() {
                stage_dir(&mut stages, &parent_of(path), path)?;
            }
        }
        let mut done = Vec::new();
        let result = self.place(&stages, &staged, &mut done);
        if let Err(e) = result {
            if !undo(done) {
                // An old file could not be put back: keep the staging
                // directories, which hold it, rather than delete it.
                for (_, t) in stages {
                    let _ = t.keep();
                }
            }
            return Err(e);
        }
        for (dir, _) in &stages {
            // Make the renames durable; a file system that cannot sync a
            // directory has still renamed.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }

    fn place(
        &self,
        stages: &[(PathBuf, tempfile::TempDir)],
        staged: &[PathBuf],
        done: &mut Vec<Done>,
    ) -> std::io::Result<()> {
        let stage_of = |path: &Path| {
            let dir = parent_of(path);
            stages
                .iter()
                .find(|(d, _)| *d == dir)
                .map(|(_, t)| t.path().to_path_buf())
        };
        for (i, ((path, _), tmp)) in self.files.iter().zip(staged).enumerate() {
            if let Some(stage) = stage_of(path) {
                move_aside(path, &stage.join(format!("old-{i}")), done)?;
            }
            fault("DHOLE_FAULT_RENAME", path)
                .and_then(|()| std::fs::rename(tmp, path))
                .map_err(|e| named(path, e, "move into place"))?;
            done.push(Done::Placed {
                target: path.clone(),
            });
        }
        for (j, path) in self.removals.iter().enumerate() {
            if !path.exists() {
                continue;
            }
            if let Some(stage) = stage_of(path) {
                move_aside(path, &stage.join(format!("removed-{j}")), done)?;
            }
        }
        Ok(())
    }
}

fn parent_of(path: &Path) -> PathBuf {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf()
}

/// The staging directory for `dir`, created on first use.
fn stage_dir(
    stages: &mut Vec<(PathBuf, tempfile::TempDir)>,
    dir: &Path,
    path: &Path,
) -> std::io::Result<PathBuf> {
    if let Some((_, t)) = stages.iter().find(|(d, _)| d == dir) {
        return Ok(t.path().to_path_buf());
    }
    std::fs::create_dir_all(dir).map_err(|e| named(path, e, "create its directory"))?;
    let t = tempfile::Builder::new()
        .prefix(STAGING_PREFIX)
        .tempdir_in(dir)
        .map_err(|e| named(path, e, "create a staging directory beside"))?;
    let p = t.path().to_path_buf();
    stages.push((dir.to_path_buf(), t));
    Ok(p)
}

/// `bytes` in `tmp`, with the permissions `path` has (or ordinary ones), synced.
fn write_staged(path: &Path, tmp: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::File::create(tmp).map_err(|e| named(path, e, "write"))?;
    fault("DHOLE_FAULT_WRITE", path)
        .and_then(|()| f.write_all(bytes))
        .map_err(|e| named(path, e, "write"))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path)
            .map(|m| m.permissions().mode() & 0o777)
            .unwrap_or(0o644);
        f.set_permissions(std::fs::Permissions::from_mode(mode))
            .map_err(|e| named(path, e, "set permissions on"))?;
    }
    f.sync_all().map_err(|e| named(path, e, "write"))
}

fn move_aside(target: &Path, backup: &Path, done: &mut Vec<Done>) -> std::io::Result<()> {
    match std::fs::symlink_metadata(target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(named(target, e, "replace")),
        Ok(_) => {
            std::fs::rename(target, backup).map_err(|e| named(target, e, "replace"))?;
            done.push(Done::MovedAside {
                target: target.to_path_buf(),
                backup: backup.to_path_buf(),
            });
            Ok(())
        }
    }
}

/// Put back what a failed commit changed, newest first; false when a step
/// could not be undone (the old file then stays in the staging directory,
/// which is kept so that nothing is lost).
fn undo(done: Vec<Done>) -> bool {
    let mut all = true;
    for step in done.into_iter().rev() {
        match step {
            Done::Placed { target } => {
                all &= std::fs::remove_file(&target).is_ok();
            }
            Done::MovedAside { target, backup } => {
                all &= std::fs::rename(&backup, &target).is_ok();
            }
        }
    }
    all
}

/// The test fault hook: fail when `var` names `path`'s file name.
fn fault(var: &str, path: &Path) -> std::io::Result<()> {
    match std::env::var_os(var) {
        Some(name) if path.file_name() == Some(name.as_os_str()) => {
            Err(std::io::Error::other(format!("injected failure ({var})")))
        }
        _ => Ok(()),
    }
}

fn named(path: &Path, e: std::io::Error, what: &str) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: cannot {what}: {e}", path.display()))
}

/// Holding termination signals while an output set is written.
#[cfg(unix)]
mod signals {
    use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
    use std::sync::Once;

    /// Output sets being written now (several threads may write at once).
    static HOLDERS: AtomicUsize = AtomicUsize::new(0);
    /// A signal that arrived while held (0 = none).
    static PENDING: AtomicI32 = AtomicI32::new(0);
    static INSTALL: Once = Once::new();
    const HELD: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

    extern "C" fn on_signal(sig: libc::c_int) {
        if HOLDERS.load(Ordering::SeqCst) > 0 {
            PENDING.store(sig, Ordering::SeqCst);
        } else {
            take_default(sig);
        }
    }

    /// Die of `sig` as if no handler were installed (async-signal-safe).
    fn take_default(sig: libc::c_int) {
        // SAFETY: signal() and raise() are async-signal-safe; SIG_DFL is a
        // valid disposition for every signal in HELD.
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
    }

    fn install() {
        INSTALL.call_once(|| {
            for sig in HELD {
                // SAFETY: a zeroed sigaction is valid; the handler only
                // touches atomics and async-signal-safe calls. A signal
                // the user set to be ignored stays ignored.
                unsafe {
                    let mut old: libc::sigaction = std::mem::zeroed();
                    if libc::sigaction(sig, std::ptr::null(), &mut old) != 0
                        || old.sa_sigaction == libc::SIG_IGN
                    {
                        continue;
                    }
                    let mut sa: libc::sigaction = std::mem::zeroed();
                    sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                    sa.sa_flags = libc::SA_RESTART;
                    libc::sigemptyset(&mut sa.sa_mask);
                    libc::sigaction(sig, &sa, std::ptr::null_mut());
                }
            }
        });
    }

    /// While alive, termination signals wait; on drop a waiting one acts.
    pub struct Hold;

    impl Hold {
        pub fn new() -> Hold {
            install();
            HOLDERS.fetch_add(1, Ordering::SeqCst);
            Hold
        }
    }

    impl Drop for Hold {
        fn drop(&mut self) {
            if HOLDERS.fetch_sub(1, Ordering::SeqCst) == 1 {
                let sig = PENDING.swap(0, Ordering::SeqCst);
                if sig != 0 {
                    take_default(sig);
                }
            }
        }
    }
}

#[cfg(not(unix))]
mod signals {
    pub struct Hold;
    impl Hold {
        pub fn new() -> Hold {
            Hold
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn files_written_together_replace_their_targets() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.json"), dir.path().join("sub/b.txt"));
        std::fs::write(&a, "old").unwrap();
        write_all_atomic(&[(&a, b"new a"), (&b, b"new b")]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
        assert_eq!(names(dir.path()), ["a.json", "sub"]);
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
        assert_eq!(names(dir.path()), ["a.json", "blocker"]);
    }

    #[test]
    fn a_directory_in_the_way_of_the_last_file_leaves_the_old_set() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (
            dir.path().join("a"),
            dir.path().join("b"),
            dir.path().join("c"),
        );
        std::fs::write(&a, "old a").unwrap();
        std::fs::write(&b, "old b").unwrap();
        std::fs::create_dir(&c).unwrap();
        let e = write_all_atomic(&[(&a, b"new"), (&b, b"new"), (&c, b"new")]).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        assert_eq!(std::fs::read(&b).unwrap(), b"old b");
        assert_eq!(names(dir.path()), ["a", "b", "c"]);
    }

    #[test]
    fn removals_go_with_the_set() {
        let dir = tempfile::tempdir().unwrap();
        let (a, stale) = (dir.path().join("a"), dir.path().join("stale.png"));
        std::fs::write(&stale, "old picture").unwrap();
        let mut set = OutputSet::new();
        set.add(&a, b"new".to_vec()).remove(&stale);
        set.commit().unwrap();
        assert_eq!(names(dir.path()), ["a"]);
    }
}
