//! Constants of portrait format v1 (header, section table, limits, encodings) that the
//! reader here and the writer in `bake/` share; each section's own constants are in its
//! module under `sections`. docs/FORMAT.md is the specification.

/// First eight bytes of every portrait (PNG-style: catches text-mode and 7-bit damage).
pub const MAGIC: [u8; 8] = [0x89, b'Q', b'V', b'P', b'\r', b'\n', 0x1A, b'\n'];
/// Major version this player reads; a different major is refused.
pub const VERSION_MAJOR: u16 = 1;
/// Readers accept any minor of their major. A writer stamps the highest minor among the
/// sections it wrote (`sections::SectionInfo::minor`), so the minor says which sections
/// a reader may meet.
/// Size of the fixed header in bytes.
pub const HEADER_SIZE: usize = 64;
/// Size of one section table entry in bytes.
pub const SECTION_ENTRY_SIZE: usize = 32;
/// Every section starts on a multiple of this many bytes (and so does the blob).
pub const SECTION_ALIGNMENT: usize = 16;
/// Upper bound on the number of sections, so validation work is bounded.
pub const MAX_SECTIONS: u32 = 64;
/// Checksum algorithm id 1: CRC-32C (Castagnoli) of every byte of the portrait except
/// the four checksum bytes themselves: bytes [0, 28) followed by [32, total_size).
pub const CHECKSUM_CRC32C: u32 = 1;

/// The portrait checksum (algorithm `CHECKSUM_CRC32C`); `None` if shorter than a header.
pub fn portrait_checksum(bytes: &[u8]) -> Option<u32> {
    let before = bytes.get(..header::CHECKSUM)?;
    let after = bytes.get(header::CHECKSUM + 4..)?;
    Some(crate::crc32c::update(crate::crc32c::checksum(before), after))
}

/// Section flag bit: a reader that does not know this tag must refuse the portrait.
pub const FLAG_REQUIRED: u32 = 1;

/// Header field offsets.
pub mod header {
    pub const MAGIC: usize = 0;
    pub const MAJOR: usize = 8;
    pub const MINOR: usize = 10;
    pub const HEADER_SIZE: usize = 12;
    pub const TOTAL_SIZE: usize = 16;
    pub const CHECKSUM_ALGORITHM: usize = 24;
    pub const CHECKSUM: usize = 28;
    pub const SECTION_COUNT: usize = 32;
    pub const FLAGS: usize = 36;
    pub const SECTION_TABLE_OFFSET: usize = 40;
}

/// Size in bytes of one record of the `FORC`, `EXCI` and `IRFT` tables (four u32 each).
pub const RECORD_SIZE: usize = 16;

/// Upper bounds that keep every size computation far from overflow on 32-bit targets too.
pub mod limits {
    pub const MAX_REDUCED_DIM: u32 = 1024;
    pub const MAX_VERTICES: u32 = 1 << 24;
    pub const MAX_IRFS: u32 = 1 << 24;
    pub const MAX_ENTRIES: u32 = 1 << 16;
}

/// How trajectory samples (and velocity samples) are stored.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// IEEE binary32, 4 bytes a value.
    F32 = 0,
    /// IEEE binary16, 2 bytes a value.
    F16 = 1,
    /// Signed 16-bit fixed point: value = raw × scale[irf][coordinate] (`QSCL`).
    Fixed16 = 2,
}

impl Encoding {
    pub fn from_u32(value: u32) -> Option<Self> {
        match value {
            0 => Some(Self::F32),
            1 => Some(Self::F16),
            2 => Some(Self::Fixed16),
            _ => None,
        }
    }

    /// Bytes one stored value takes.
    pub fn value_size(self) -> usize {
        match self {
            Self::F32 => 4,
            Self::F16 | Self::Fixed16 => 2,
        }
    }
}
