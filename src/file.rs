//! Reading input files: regular files only (after following symlinks), and
//! never more than a stated number of bytes, so a path to `/dev/zero`, a
//! FIFO or a huge file fails at once instead of growing the process. Every
//! loader of the library opens its input here, and so do front ends for
//! their own side files ([`read_text`]).

use crate::error::{Error, Location, Result};
use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// Largest JSON input (rigs, DH chains, materials, printer profiles) read.
pub(crate) const MAX_JSON_BYTES: u64 = 64 << 20;

fn io_error(path: &Path, kind: io::ErrorKind, msg: String) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: io::Error::new(kind, msg),
    }
}

/// Refuse anything but a regular file; `what` names what was expected
/// ("mesh file").
fn check_regular(path: &Path, meta: &std::fs::Metadata, what: &str) -> Result<()> {
    if meta.is_dir() {
        return Err(io_error(
            path,
            io::ErrorKind::IsADirectory,
            format!("is a directory, not a {what}"),
        ));
    }
    if !meta.is_file() {
        return Err(io_error(
            path,
            io::ErrorKind::InvalidInput,
            format!("is not a regular file (a device, FIFO or socket), not a {what}"),
        ));
    }
    Ok(())
}

/// Open `path` if it is a regular file; returns the file and its length.
/// The type is checked before opening (opening a FIFO would block) and again
/// on the opened file.
///
/// # Errors
/// [`Error::Io`] for a missing or unreadable path, a directory, a device, a
/// FIFO or a socket.
pub(crate) fn open_regular(path: &Path, what: &str) -> Result<(File, u64)> {
    let io_err = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    check_regular(path, &std::fs::metadata(path).map_err(io_err)?, what)?;
    let file = File::open(path).map_err(io_err)?;
    let meta = file.metadata().map_err(io_err)?;
    check_regular(path, &meta, what)?;
    Ok((file, meta.len()))
}

/// The bytes of the regular file `path`, at most `limit` of them.
///
/// # Errors
/// As [`open_regular`], and [`Error::Io`] when the file is longer than
/// `limit` bytes.
pub(crate) fn read_bytes(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>> {
    let (file, len) = open_regular(path, what)?;
    let too_large = |n: u64| {
        io_error(
            path,
            io::ErrorKind::FileTooLarge,
            format!("{n} bytes is over the {limit}-byte limit for a {what}"),
        )
    };
    if len > limit {
        return Err(too_large(len));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // One byte past the limit tells a file that grew while being read.
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// The regular file `path` (symlinks followed) as UTF-8 text, at most
/// `limit` bytes; `what` names the file in errors ("power log").
///
/// # Errors
/// [`Error::Io`] for a missing or unreadable path, a directory, a device, a
/// FIFO, a socket, or a file longer than `limit` bytes (the message names
/// `what`); invalid UTF-8 is [`Error::Parse`] at its line, the message
/// giving the byte offset.
pub fn read_text(path: &Path, limit: u64, what: &str) -> Result<String> {
    let bytes = read_bytes(path, limit, what)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
        Error::parse(
            &path.display().to_string(),
            Location::Line(line),
            format!("invalid UTF-8 at byte {at} (a {what} must be UTF-8 text)"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_fifos_and_directories_are_refused_before_reading() {
        let d = tempfile::tempdir().unwrap();
        for p in [Path::new("/dev/zero"), d.path()] {
            match read_text(p, MAX_JSON_BYTES, "rig file") {
                Err(Error::Io { source, .. }) => {
                    assert!(source.to_string().contains("rig file"), "{source}")
                }
                other => panic!("{}: {other:?}", p.display()),
            }
        }
        #[cfg(unix)]
        {
            let link = d.path().join("zero.json");
            std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
            let e = read_text(&link, MAX_JSON_BYTES, "rig file").unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
    }

    #[test]
    fn the_limit_is_exact_and_utf8_errors_give_line_and_byte() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.json");
        std::fs::write(&p, b"{\n\"a\": \"\xff\"}").unwrap();
        assert_eq!(read_bytes(&p, 11, "t").unwrap().len(), 11);
        let e = read_bytes(&p, 10, "t").unwrap_err();
        assert!(
            e.to_string().contains("11 bytes is over the 10-byte limit"),
            "{e}"
        );
        match read_text(&p, 100, "t") {
            Err(Error::Parse {
                location, message, ..
            }) => {
                assert_eq!(location, Location::Line(2));
                assert!(message.contains("byte 8"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }
}
