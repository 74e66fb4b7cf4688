//! Reading a text input file (a profile, a configuration, a URDF) with bounds on what it may
//! cost: regular files only, at most a given size, within a time limit.
//!
//! A path can name anything: a FIFO (opening it for reading blocks until a writer comes, and
//! reading blocks until it writes), a character device (`/dev/zero` never ends), a directory,
//! or a regular file of gigabytes. [`read_text`] opens the path with `O_NONBLOCK` (so a FIFO
//! or a device cannot block the open), checks with `fstat` on the open descriptor (no race
//! with a rename between check and open) that it is a regular file no larger than the limit,
//! and reads at most `limit + 1` bytes in chunks, giving up past [`READ_TIME_LIMIT`]. A read
//! of a regular file on a local disk does not block for long; one on a hung network file
//! system can block inside a single `read(2)`, which no user-space check can interrupt, so
//! callers that must stay responsive read on a thread of their own.

use std::fmt;
use std::io::Read;
use std::path::Path;
use std::time::{Duration, Instant};

/// Largest profile or configuration file accepted (bytes): the project's profiles are
/// about 2 KiB, so 1 MiB leaves ample room while bounding the memory and parse time.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest URDF accepted (bytes): the Shadow hand's URDF is about 60 KiB.
pub const MAX_URDF_BYTES: u64 = 16 << 20;
/// A file read is abandoned after this long (s) between chunks.
pub const READ_TIME_LIMIT: Duration = Duration::from_secs(2);
/// Bytes read per `read(2)`; the time limit is checked between chunks.
const CHUNK: usize = 64 * 1024;

/// Why a file was not read.
#[derive(Debug)]
pub enum TextFileError {
    /// Opening, `fstat` or reading failed.
    Io(std::io::Error),
    /// Not a regular file: a directory, FIFO, socket or device ("a directory", …).
    NotRegular(&'static str),
    /// Larger than the limit (bytes: size or at least, limit).
    TooLarge(u64, u64),
    /// Reading took longer than [`READ_TIME_LIMIT`].
    TooSlow,
    /// Not UTF-8.
    NotUtf8,
}

impl fmt::Display for TextFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TextFileError::Io(e) => write!(f, "cannot read: {e}"),
            TextFileError::NotRegular(what) => write!(f, "not a regular file ({what})"),
            TextFileError::TooLarge(size, limit) => write!(f, "too large: {size} bytes, the limit is {limit} bytes"),
            TextFileError::TooSlow => write!(f, "reading took longer than {} s", READ_TIME_LIMIT.as_secs_f64()),
            TextFileError::NotUtf8 => write!(f, "not UTF-8 text"),
        }
    }
}

impl std::error::Error for TextFileError {}

fn kind_of(ft: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a directory"
    } else {
        "not a plain file"
    }
}

fn open_nonblocking(path: &Path) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // O_NONBLOCK: a FIFO opens at once (no wait for a writer), a device cannot block the
        // open; O_NOCTTY: a terminal does not become the controlling one.
        options.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    options.open(path)
}

/// Reads `path` as UTF-8 text if it is a regular file of at most `limit` bytes (see the
/// module documentation).
pub fn read_text(path: &Path, limit: u64) -> Result<String, TextFileError> {
    let started = Instant::now();
    let file = open_nonblocking(path).map_err(TextFileError::Io)?;
    let meta = file.metadata().map_err(TextFileError::Io)?;
    if !meta.file_type().is_file() {
        return Err(TextFileError::NotRegular(kind_of(meta.file_type())));
    }
    if meta.len() > limit {
        return Err(TextFileError::TooLarge(meta.len(), limit));
    }
    // The size can change after fstat (a file being written): read at most limit + 1 bytes.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    let mut chunk = vec![0u8; CHUNK];
    let mut file = file.take(limit + 1);
    loop {
        if started.elapsed() > READ_TIME_LIMIT {
            return Err(TextFileError::TooSlow);
        }
        match file.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => bytes.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(TextFileError::Io(e)),
        }
    }
    if bytes.len() as u64 > limit {
        return Err(TextFileError::TooLarge(bytes.len() as u64, limit));
    }
    String::from_utf8(bytes).map_err(|_| TextFileError::NotUtf8)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("vm-core-text-file-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn reads_a_small_file() {
        let dir = scratch("small");
        let p = dir.join("a.toml");
        std::fs::write(&p, "x = 1\n").unwrap();
        assert_eq!(read_text(&p, 100).unwrap(), "x = 1\n");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn refuses_what_is_not_a_bounded_regular_file() {
        let dir = scratch("hostile");
        let big = dir.join("big.toml");
        std::fs::write(&big, vec![b'#'; 1001]).unwrap();
        assert!(matches!(read_text(&big, 1000), Err(TextFileError::TooLarge(1001, 1000))), "size");
        assert!(matches!(read_text(&dir, 1000), Err(TextFileError::NotRegular("a directory"))));
        let e = read_text(Path::new("/dev/zero"), 1000).unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
        #[cfg(unix)]
        {
            // A FIFO with no writer: a blocking open would hang here for ever.
            let fifo = dir.join("fifo");
            let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
            // SAFETY: a valid NUL-terminated path.
            assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
            let t = Instant::now();
            let e = read_text(&fifo, 1000).unwrap_err();
            assert!(e.to_string().contains("a FIFO"), "{e}");
            assert!(t.elapsed() < Duration::from_secs(1));
        }
        let bin = dir.join("bin");
        std::fs::write(&bin, [0xff, 0xfe]).unwrap();
        assert!(matches!(read_text(&bin, 1000), Err(TextFileError::NotUtf8)));
        assert!(matches!(read_text(&dir.join("none"), 1000), Err(TextFileError::Io(_))));
        std::fs::remove_dir_all(&dir).ok();
    }
}
