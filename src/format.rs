//! Constants of portrait format v1 that the reader here and the writer in `bake/` share.
//! docs/FORMAT.md is the specification; every number below appears there.

/// First eight bytes of every portrait (PNG-style: catches text-mode and 7-bit damage).
pub const MAGIC: [u8; 8] = [0x89, b'Q', b'V', b'P', b'\r', b'\n', 0x1A, b'\n'];
/// Major version this player reads; a different major is refused.
pub const VERSION_MAJOR: u16 = 1;
/// Newest minor version this player knows; readers accept any minor of their major.
/// A writer stamps the lowest minor that describes every section it wrote: 0 for the
/// v1.0 sections, 1 once `TRIS`, `BNDS` or `NBAS` is present.
pub const VERSION_MINOR: u16 = 1;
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

/// Section tags: four ASCII bytes read as a little-endian u32.
pub mod tag {
    const fn fourcc(s: &[u8; 4]) -> u32 {
        u32::from_le_bytes(*s)
    }
    /// Counts and scalar parameters (required).
    pub const META: u32 = fourcc(b"META");
    /// Rest positions, f32 xyz per vertex (required).
    pub const REST: u32 = fourcc(b"REST");
    /// Basis U, f32, vertex-major: [vertex][mode][xyz] (required).
    pub const BASIS: u32 = fourcc(b"BASI");
    /// Forces: continuation ranges, then rest states (required).
    pub const FORCES: u32 = fourcc(b"FORC");
    /// Excitations: force and IRF range (required).
    pub const EXCITATIONS: u32 = fourcc(b"EXCI");
    /// IRF table: sample range and owning palette entry (required).
    pub const IRFS: u32 = fourcc(b"IRFT");
    /// IRF start states (q, q̇), f32 (required).
    pub const STARTS: u32 = fourcc(b"STRT");
    /// Trajectory samples of q (required).
    pub const TRAJECTORY: u32 = fourcc(b"TRAJ");
    /// Trajectory samples of q̇ (optional).
    pub const VELOCITIES: u32 = fourcc(b"TVEL");
    /// Per-IRF dequantisation scales (required when the encoding is fixed16).
    pub const SCALES: u32 = fourcc(b"QSCL");
    /// Excitation names (optional).
    pub const NAMES: u32 = fourcc(b"NAME");
    /// Render triangles and vertex-to-triangle adjacency, for normals (optional, v1.1).
    pub const TRIANGLES: u32 = fourcc(b"TRIS");
    /// Per-mode extents and per-rest-state and per-IRF boxes, for bounds (optional, v1.1).
    pub const BOUNDS: u32 = fourcc(b"BNDS");
    /// Linear normal basis: rest normals and their derivatives per mode (optional, v1.1).
    pub const NORMAL_BASIS: u32 = fourcc(b"NBAS");
}

/// Byte size of the `META` section and its field offsets.
pub mod meta {
    pub const SIZE: usize = 64;
    pub const VERTEX_COUNT: usize = 0;
    pub const REDUCED_DIM: usize = 4;
    pub const EXCITATION_COUNT: usize = 8;
    pub const FORCE_COUNT: usize = 12;
    pub const IRF_COUNT: usize = 16;
    pub const SAMPLE_COUNT: usize = 20;
    pub const SAMPLE_DT_S: usize = 24;
    pub const TAU_C_S: usize = 28;
    pub const LAMBDA_PER_S: usize = 32;
    pub const REST_TOLERANCE: usize = 36;
    pub const ENCODING: usize = 40;
    /// Bytes [44, 64) are reserved: written as zero, ignored by readers.
    pub const RESERVED: usize = 44;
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
