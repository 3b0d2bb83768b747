//! Every outcome of a fallible call, as one C enum: `Ok` and one code per failure.
//! Codes are never reused; a retired code stays reserved (rustls-ffi's discipline).

/// Result of every fallible `qv_` call. `QV_OK` is zero.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(non_camel_case_types)]
pub enum qv_status {
    /// Success.
    QV_OK = 0,
    /// A required pointer argument was NULL.
    QV_ERROR_NULL_POINTER = 1,
    /// The bytes do not start with the portrait magic.
    QV_ERROR_BAD_MAGIC = 2,
    /// The portrait's major version is not one this player reads.
    QV_ERROR_UNSUPPORTED_VERSION = 3,
    /// The buffer is shorter than the portrait says it is.
    QV_ERROR_TRUNCATED = 4,
    /// A byte after the header was altered: the stored checksum does not match.
    QV_ERROR_CHECKSUM = 5,
    /// The checksum matches but the contents are inconsistent (bad count, index, layout).
    QV_ERROR_MALFORMED = 6,
    /// A pointer does not have the alignment the call requires.
    QV_ERROR_MISALIGNED = 7,
    /// An output buffer, or the player memory, is too small.
    QV_ERROR_BUFFER_TOO_SMALL = 8,
    /// An argument is out of range (index, vertex range, negative time step).
    QV_ERROR_OUT_OF_RANGE = 9,
    /// A float argument or a stored float is NaN or infinite.
    QV_ERROR_NOT_FINITE = 10,
    /// The portrait lacks the optional section this call needs (names, for example).
    QV_ERROR_MISSING_SECTION = 11,
    /// The portrait needs a section or encoding this build of the player leaves out.
    QV_ERROR_UNSUPPORTED_FEATURE = 12,
    /// No excitation has the given name.
    QV_ERROR_NOT_FOUND = 13,
    /// The player memory does not hold an initialised player.
    QV_ERROR_BAD_PLAYER = 14,
    /// The data is stored in a layout this call cannot describe (a blocked basis asked
    /// for by `qv_portrait_basis`: use `qv_portrait_basis_layout`).
    QV_ERROR_UNSUPPORTED_LAYOUT = 15,
    /// Players passed together belong to different portraits.
    QV_ERROR_PORTRAIT_MISMATCH = 16,
}

pub use qv_status as Status;

/// `Result` with a `Status` error, for the Rust side of the player.
pub type QvResult<T> = Result<T, Status>;

impl Status {
    /// Static, NUL-terminated description of a raw status value; unknown values are fine.
    pub fn describe(code: u32) -> &'static [u8] {
        match code {
            0 => b"ok\0",
            1 => b"null pointer\0",
            2 => b"bad magic: not a quaver portrait\0",
            3 => b"unsupported portrait version\0",
            4 => b"truncated: buffer shorter than the portrait\0",
            5 => b"checksum mismatch: portrait bytes were altered\0",
            6 => b"malformed portrait\0",
            7 => b"misaligned pointer\0",
            8 => b"buffer too small\0",
            9 => b"argument out of range\0",
            10 => b"not finite (NaN or infinity)\0",
            11 => b"missing optional section\0",
            12 => b"feature not built into this player\0",
            13 => b"not found\0",
            14 => b"not an initialised player\0",
            15 => b"stored in a layout this call cannot describe\0",
            16 => b"players of different portraits\0",
            _ => b"unknown status\0",
        }
    }

    /// The description without its terminating NUL.
    pub fn as_str(self) -> &'static str {
        let bytes = Self::describe(self as u32);
        let text = bytes.split_last().map_or(bytes, |(_, rest)| rest);
        core::str::from_utf8(text).unwrap_or("unknown status")
    }
}

impl core::fmt::Display for Status {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}
