//! `MwStatus`: the C result codes, and the one place errors map to them.

use crate::error::Error;

/// Result code of every fallible morphwatt call. `MW_OK` is 0; every other
/// value is an error whose message `mw_last_error()` returns. The numbers are
/// fixed forever: new codes get new numbers, retired ones stay reserved.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwStatus {
    /// Success.
    MW_OK = 0,
    /// A required pointer argument was NULL.
    MW_ERR_NULL_POINTER = 1,
    /// An argument is unusable: a length that is not a multiple of 3, unknown
    /// flag bits, a misaligned pointer, a path that is not valid text.
    MW_ERR_INVALID_ARGUMENT = 2,
    /// The output buffer is too small; the needed element count was written to
    /// `*needed`.
    MW_ERR_BUFFER_TOO_SMALL = 3,
    /// The file could not be read or written (missing, a directory, a device
    /// or FIFO, no permission, over the size limit).
    MW_ERR_IO = 4,
    /// The file is malformed; the message names the line or byte offset.
    MW_ERR_PARSE = 5,
    /// The file is not STL, OBJ or OFF, or the save format is unknown.
    MW_ERR_UNSUPPORTED_FORMAT = 6,
    /// A coordinate is NaN or infinite.
    MW_ERR_NON_FINITE = 7,
    /// A triangle refers to a vertex that does not exist.
    MW_ERR_INDEX_OUT_OF_RANGE = 8,
    /// The mesh does not meet the operation's precondition.
    MW_ERR_INVALID_MESH = 9,
    /// A bug in morphwatt was caught at the boundary (please report it); no
    /// output was written.
    MW_ERR_INTERNAL = 10,
    /// A linear system could not be solved: the constraints leave part of the
    /// mesh free to move, or the factorisation failed. Nothing was written.
    MW_ERR_SINGULAR = 11,
    /// A device (a power meter's serial port) is missing, busy or silent.
    MW_ERR_DEVICE = 12,
}

impl From<&Error> for MwStatus {
    fn from(e: &Error) -> MwStatus {
        match e {
            Error::Io { .. } => MwStatus::MW_ERR_IO,
            Error::Parse { .. } => MwStatus::MW_ERR_PARSE,
            Error::UnsupportedFormat { .. } => MwStatus::MW_ERR_UNSUPPORTED_FORMAT,
            Error::NonFinite { .. } => MwStatus::MW_ERR_NON_FINITE,
            Error::IndexOutOfRange { .. } => MwStatus::MW_ERR_INDEX_OUT_OF_RANGE,
            Error::InvalidArgument(_) | Error::InvalidSetting { .. } => {
                MwStatus::MW_ERR_INVALID_ARGUMENT
            }
            Error::InvalidMesh(_) => MwStatus::MW_ERR_INVALID_MESH,
            Error::BufferTooSmall { .. } => MwStatus::MW_ERR_BUFFER_TOO_SMALL,
            Error::NullPointer(_) => MwStatus::MW_ERR_NULL_POINTER,
            Error::Internal(_) => MwStatus::MW_ERR_INTERNAL,
            Error::Singular(_) => MwStatus::MW_ERR_SINGULAR,
            Error::Device { .. } => MwStatus::MW_ERR_DEVICE,
        }
    }
}
