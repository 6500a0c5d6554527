//! The crate's one error type.
//!
//! Every fallible function in morphwatt returns [`Result<T>`]. Each variant names
//! what is wrong and, for file input, where (the file, and the line or byte offset).
//! The C ABI maps each variant to one `MwStatus` code in `ffi::status`; nothing else
//! in the crate knows about status codes.

use std::fmt;
use std::path::PathBuf;

/// Where in an input a problem was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// 1-based line number in a text file.
    Line(usize),
    /// 0-based byte offset in a binary file.
    Byte(u64),
    /// The whole input (for example: it is empty).
    Whole,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::Whole => write!(f, "whole input"),
        }
    }
}

/// Everything that can go wrong in morphwatt.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A mesh file is malformed.
    #[error("{source_name}: {}{message}", at(location))]
    Parse {
        /// File name (or `<memory>` for buffers).
        source_name: String,
        /// Line or byte offset of the first problem.
        location: Location,
        /// What is wrong there.
        message: String,
    },
    /// The input's format is not one morphwatt reads or writes.
    #[error("{source_name}: unsupported format: {reason}")]
    UnsupportedFormat {
        /// File name (or `<memory>`).
        source_name: String,
        /// Why it was not recognised.
        reason: String,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({value})")]
    NonFinite {
        /// 0-based vertex index.
        vertex: usize,
        /// The offending value.
        value: f64,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but the mesh has {vertex_count} vertices")]
    IndexOutOfRange {
        /// 0-based face index.
        face: usize,
        /// The offending vertex index.
        index: u64,
        /// How many vertices there are.
        vertex_count: usize,
    },
    /// A caller passed an argument that cannot be used.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// One setting of a settings struct is out of range: `setting` is the
    /// field's Rust name as written in its struct (`"travel_speed_mm_s"` of
    /// [`PrintSettings`](crate::energy::model::PrintSettings), `"line_width"`
    /// of [`InfillSettings`](crate::slice::infill::InfillSettings); a field
    /// of an enum variant is `field.variant_field`, as `"heights.cusp"`), so a
    /// front end can name its own option for it without reading the message.
    /// Shown, and mapped to a C status, as [`Error::InvalidArgument`].
    #[error("invalid argument: {message}")]
    InvalidSetting {
        /// The settings field that is wrong.
        setting: &'static str,
        /// What is wrong with it (the setting's value and unit).
        message: String,
    },
    /// A mesh does not meet an algorithm's precondition.
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// A caller's output buffer is too small.
    #[error("buffer too small: {needed} elements needed, {given} given")]
    BufferTooSmall {
        /// Elements the output needs.
        needed: usize,
        /// Elements the caller's buffer holds.
        given: usize,
    },
    /// A linear system has no unique solution (a singular or indefinite matrix,
    /// or a factorisation that ran out of memory): nothing was written.
    #[error("singular system: {0}")]
    Singular(String),
    /// A required pointer was null (C ABI only).
    #[error("null pointer: {0}")]
    NullPointer(&'static str),
    /// A device (a power meter's serial port) is missing, busy, or stopped
    /// answering.
    #[error("device {device}: {message}")]
    Device {
        /// The port or device name (`/dev/ttyUSB0`).
        device: String,
        /// What went wrong.
        message: String,
    },
    /// A bug in morphwatt: a panic caught at the C boundary.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// "line 3: " / "byte 80: " / "" (for the whole input) before a message.
fn at(l: &Location) -> String {
    match l {
        Location::Whole => String::new(),
        other => format!("{other}: "),
    }
}

/// `std::result::Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::InvalidSetting`] about the field `setting`.
    pub fn setting(setting: &'static str, message: impl Into<String>) -> Self {
        Error::InvalidSetting {
            setting,
            message: message.into(),
        }
    }

    /// The settings field this error is about, for an
    /// [`Error::InvalidSetting`]; `None` for every other error.
    pub fn setting_name(&self) -> Option<&'static str> {
        match self {
            Error::InvalidSetting { setting, .. } => Some(*setting),
            _ => None,
        }
    }

    /// This error with `prefix` put before its message, keeping its variant
    /// (and its setting): for an [`Error::InvalidArgument`],
    /// [`Error::InvalidSetting`] or [`Error::Singular`] that a caller places
    /// ("layer 3: ...", "ellipsoid of bone 2: ..."); other errors are returned
    /// as they are.
    pub fn prefixed(self, prefix: &str) -> Self {
        match self {
            Error::InvalidArgument(m) => Error::InvalidArgument(format!("{prefix}{m}")),
            Error::InvalidSetting { setting, message } => Error::InvalidSetting {
                setting,
                message: format!("{prefix}{message}"),
            },
            Error::Singular(m) => Error::Singular(format!("{prefix}{m}")),
            other => other,
        }
    }

    /// This error with its setting renamed from `from` to `to` (for a
    /// function that passes its settings' values on to another settings
    /// struct, so the error names the caller's field); other errors as they
    /// are.
    pub fn renamed(self, from: &str, to: &'static str) -> Self {
        match self {
            Error::InvalidSetting { setting, message } if setting == from => {
                Error::InvalidSetting {
                    setting: to,
                    message,
                }
            }
            other => other,
        }
    }

    /// A parse error at `location` of `source_name`.
    pub fn parse(source_name: &str, location: Location, message: impl Into<String>) -> Self {
        Error::Parse {
            source_name: source_name.to_string(),
            location,
            message: message.into(),
        }
    }
}
