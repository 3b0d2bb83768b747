//! `META`: counts and scalar parameters (64 bytes, required). Every other section's size
//! follows from these counts.

use crate::bytes::{f32_at, u32_at};
use crate::format::{limits, Encoding};
use crate::sections::{fourcc, no_contents, SectionInfo, Unbuilt};
use crate::status::{QvResult, Status};

pub const TAG: u32 = fourcc(b"META");

pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: true, minor: 0, built: true, unbuilt: Unbuilt::Refuse, validate: no_contents };

/// Byte size of the section and its field offsets.
pub mod field {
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
    /// `UpAxis` (since v1.9; zero, +Z, before).
    pub const UP_AXIS: usize = 44;
    /// Bytes [48, 64) are reserved: written as zero, ignored by readers.
    pub const RESERVED: usize = 48;
}

/// Counts and scalar parameters from the `META` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Meta {
    pub vertex_count: u32,
    pub reduced_dim: u32,
    pub excitation_count: u32,
    pub force_count: u32,
    pub irf_count: u32,
    pub sample_count: u32,
    pub sample_dt_s: f32,
    /// Velocity weight of the lookup distance d² = |Δq|² + τ_c²|Δq̇|², in seconds.
    pub tau_c_s: f32,
    /// Decay rate of the mismatch blend e^(−λτ), per second.
    pub lambda_per_s: f32,
    /// The player stops once d(x, rest) falls below this (reduced units).
    pub rest_tolerance: f32,
    pub encoding: Encoding,
    pub up: UpAxis,
}

/// Which way is up in the portrait's frame: what gravity pulled against in the bake, so
/// that a viewer, an export or an engine component stands the body upright. Stored as a
/// `u32` in `META`; 0 (+Z) is what portraits from before v1.9 hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum UpAxis {
    PosZ = 0,
    PosY = 1,
    PosX = 2,
    NegX = 3,
    NegY = 4,
    NegZ = 5,
}

impl UpAxis {
    pub const ALL: [UpAxis; 6] = [UpAxis::PosZ, UpAxis::PosY, UpAxis::PosX, UpAxis::NegX, UpAxis::NegY, UpAxis::NegZ];

    pub fn from_u32(code: u32) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }

    /// The unit vector.
    pub const fn vector(self) -> [f32; 3] {
        match self {
            UpAxis::PosX => [1.0, 0.0, 0.0],
            UpAxis::NegX => [-1.0, 0.0, 0.0],
            UpAxis::PosY => [0.0, 1.0, 0.0],
            UpAxis::NegY => [0.0, -1.0, 0.0],
            UpAxis::PosZ => [0.0, 0.0, 1.0],
            UpAxis::NegZ => [0.0, 0.0, -1.0],
        }
    }

    /// As a scene names it: `"+x"`, `"-y"`, ...
    pub const fn name(self) -> &'static str {
        match self {
            UpAxis::PosX => "+x",
            UpAxis::NegX => "-x",
            UpAxis::PosY => "+y",
            UpAxis::NegY => "-y",
            UpAxis::PosZ => "+z",
            UpAxis::NegZ => "-z",
        }
    }
}

/// Reads and checks every field: counts inside the format's limits, scalars finite and
/// in range, an encoding this build decodes.
pub(crate) fn read(b: &[u8]) -> QvResult<Meta> {
    const MALFORMED: Status = Status::QV_ERROR_MALFORMED;
    if b.len() < field::SIZE {
        return Err(MALFORMED);
    }
    let u = |at| u32_at(b, at);
    let f = |at| f32_at(b, at);
    let encoding = Encoding::from_u32(u(field::ENCODING)?).ok_or(MALFORMED)?;
    if encoding != Encoding::F32 && !cfg!(feature = "quantized") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    let m = Meta {
        vertex_count: u(field::VERTEX_COUNT)?,
        reduced_dim: u(field::REDUCED_DIM)?,
        excitation_count: u(field::EXCITATION_COUNT)?,
        force_count: u(field::FORCE_COUNT)?,
        irf_count: u(field::IRF_COUNT)?,
        sample_count: u(field::SAMPLE_COUNT)?,
        sample_dt_s: f(field::SAMPLE_DT_S)?,
        tau_c_s: f(field::TAU_C_S)?,
        lambda_per_s: f(field::LAMBDA_PER_S)?,
        rest_tolerance: f(field::REST_TOLERANCE)?,
        encoding,
        up: UpAxis::from_u32(u(field::UP_AXIS)?).ok_or(MALFORMED)?,
    };
    let counts_ok = (1..=limits::MAX_VERTICES).contains(&m.vertex_count)
        && (1..=limits::MAX_REDUCED_DIM).contains(&m.reduced_dim)
        && (1..=limits::MAX_ENTRIES).contains(&m.excitation_count)
        && (1..=limits::MAX_ENTRIES).contains(&m.force_count)
        && (1..=limits::MAX_IRFS).contains(&m.irf_count)
        && m.sample_count <= u32::MAX / limits::MAX_REDUCED_DIM;
    if !counts_ok {
        return Err(MALFORMED);
    }
    let scalars = [m.sample_dt_s, m.tau_c_s, m.lambda_per_s, m.rest_tolerance];
    if scalars.iter().any(|x| !x.is_finite()) {
        return Err(Status::QV_ERROR_NOT_FINITE);
    }
    // τ_c ≤ 1e3 s and λ ≤ 1e6 /s keep τ_c²|Δq̇|² and e^(−λτ) well inside f32.
    if !(m.sample_dt_s > 0.0) || !(0.0..=1.0e3).contains(&m.tau_c_s) || !(0.0..=1.0e6).contains(&m.lambda_per_s) || m.rest_tolerance < 0.0 {
        return Err(MALFORMED);
    }
    Ok(m)
}
