//! Opening a file a user names as an input.
//!
//! Every reader of a user's file (mission files, DEMs, obstacle files,
//! signing keys and state, plan.json) opens it here, so that a FIFO, a
//! directory or a device is refused at once instead of blocking forever
//! on the open or on a read that never ends.

use std::fs::File;
use std::io;
use std::path::Path;

/// Open `path` for reading if it is a regular file (a symbolic link to
/// one is fine); anything else is an `InvalidInput` error saying what it
/// is. The open itself cannot block: on Unix it is non-blocking, which
/// changes nothing for a regular file and lets a FIFO be seen and refused.
pub(crate) fn open_regular_file(path: &Path) -> io::Result<File> {
    let file = open_nonblocking(path)?;
    let kind = file.metadata()?.file_type();
    if kind.is_file() {
        return Ok(file);
    }
    Err(io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("not a regular file ({})", describe(&kind)),
    ))
}

#[cfg(unix)]
fn open_nonblocking(path: &Path) -> io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
}

#[cfg(not(unix))]
fn open_nonblocking(path: &Path) -> io::Result<File> {
    File::open(path)
}

fn describe(kind: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return "a FIFO";
        }
        if kind.is_socket() {
            return "a socket";
        }
        if kind.is_char_device() || kind.is_block_device() {
            return "a device";
        }
    }
    if kind.is_dir() {
        "a directory"
    } else {
        "not a file"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_open_and_the_rest_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("a");
        std::fs::write(&f, "x").unwrap();
        assert!(open_regular_file(&f).is_ok());
        let e = open_regular_file(dir.path()).unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        #[cfg(unix)]
        {
            let fifo = dir.path().join("fifo");
            let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
            // SAFETY: a valid NUL-terminated path.
            assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
            let e = open_regular_file(&fifo).unwrap_err();
            assert!(e.to_string().contains("a FIFO"), "{e}");
            assert!(open_regular_file(Path::new("/dev/zero")).is_err());
        }
    }
}
