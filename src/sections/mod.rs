//! The portrait's sections, one module each (layout, validation, accessors), and the one
//! registry that the reader, the baker's writer, `quaver inspect` and the fuzz seeds walk.
//! docs/FORMAT.md specifies each section; docs/ARCHITECTURE.md shows where this sits.
//!
//! Adding a section: a module here with its `INFO` and its `impl Portrait` accessor, one
//! line in `REGISTRY`, its writer in `bake/src/pack/`, and its subsection in FORMAT.md.

use crate::status::{QvResult, Status};

pub mod attributes;
pub mod basis;
pub mod bounds;
pub mod excitations;
pub mod forces;
pub mod hits;
pub mod irfs;
pub mod lookup_index;
pub mod materials;
pub mod meta;
pub mod mixes;
pub mod names;
pub mod normal_basis;
pub mod rest;
pub mod ring;
pub mod scales;
pub mod starts;
pub mod strengths;
pub mod trajectory;
pub mod transfer;
pub mod transport;
pub mod triangles;
pub mod velocities;

pub use excitations::Excitation;
pub use irfs::Irf;
pub use meta::Meta;

/// A validated portrait: the caller's bytes, the counts of `META`, and a view of each
/// section. Cheap to copy: it holds only slices of the caller's bytes. `Portrait::open`
/// (in `portrait`) builds it; the section modules below give its accessors.
#[derive(Clone, Copy)]
pub struct Portrait<'a> {
    pub(crate) bytes: &'a [u8],
    pub(crate) meta: Meta,
    /// Each registered section's bytes, by registry position; `None` when absent.
    pub(crate) slots: [Option<&'a [u8]>; COUNT],
    // The required sections, laid out once: the run-time path reads them every call.
    pub(crate) rest: &'a [f32],
    pub(crate) basis: basis::Basis<'a>,
    pub(crate) forces: &'a [u32],
    pub(crate) force_rest: &'a [f32],
    pub(crate) excitations: &'a [u32],
    pub(crate) irfs: &'a [u32],
    pub(crate) starts: &'a [f32],
    pub(crate) trajectory: trajectory::Samples<'a>,
    pub(crate) velocities: Option<trajectory::Samples<'a>>,
    pub(crate) scales: &'a [f32],
}

impl<'a> Portrait<'a> {
    pub fn meta(&self) -> &Meta {
        &self.meta
    }

    /// The whole blob, as given to `open`.
    pub fn bytes(&self) -> &'a [u8] {
        self.bytes
    }

    pub fn reduced_dim(&self) -> usize {
        self.meta.reduced_dim as usize
    }

    /// The bytes of the section at registry position `slot`, when present.
    pub(crate) fn slot(&self, slot: usize) -> Option<&'a [u8]> {
        self.slots.get(slot).copied().flatten()
    }

    /// The bytes of section `tag`, when present (whether or not this build reads it).
    pub fn section(&self, tag: u32) -> Option<&'a [u8]> {
        self.slot(slot_of(tag)?)
    }
}

pub(crate) const MALFORMED: Status = Status::QV_ERROR_MALFORMED;

/// Largest magnitude a stored float may have. It keeps U·q, distances and blends finite
/// for every reduced dimension the format allows (|U q| ≤ 1024 · 1e15 · 1e15 < f32::MAX).
pub const MAX_STORED_MAGNITUDE: f32 = 1.0e15;

/// A stored float: finite (else NOT_FINITE) and at most `MAX_STORED_MAGNITUDE` (else
/// MALFORMED).
pub(crate) fn plausible(x: f32) -> QvResult<()> {
    if !x.is_finite() {
        Err(Status::QV_ERROR_NOT_FINITE)
    } else if x.abs() > MAX_STORED_MAGNITUDE {
        Err(MALFORMED)
    } else {
        Ok(())
    }
}

pub(crate) fn all_plausible(values: &[f32]) -> QvResult<()> {
    values.iter().try_for_each(|&x| plausible(x))
}

/// `[first, first + count)` lies inside `[0, limit)`.
pub(crate) fn in_range(first: u32, count: u32, limit: u32) -> bool {
    first.checked_add(count).is_some_and(|end| end <= limit)
}

/// What a build of the player does with a section it knows but was built without
/// (its Cargo feature is off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unbuilt {
    /// Playback would be wrong without it: refuse with `UNSUPPORTED_FEATURE`.
    Refuse,
    /// Playback is right without it (a renderer call needs it, or it only makes playback
    /// faster or closer): skip it; a call that needs it reports the feature missing.
    Skip,
}

/// One section kind: its tag, how it is flagged, the format minor that introduced it,
/// whether this build reads it, and its content validation.
#[derive(Clone, Copy)]
pub struct SectionInfo {
    /// Four ASCII bytes read as a little-endian u32.
    pub tag: u32,
    /// Whether the writer sets the required flag (readers that do not know it refuse).
    pub required: bool,
    /// Format version 1.`minor` introduced it; the writer stamps the highest it wrote.
    pub minor: u16,
    /// Built into this player (its Cargo feature is on, or it has none).
    pub built: bool,
    pub unbuilt: Unbuilt,
    /// Every count, index and float of the section, on `Portrait::open`. Called only
    /// when the section is present and built; the layout of the core sections is
    /// already checked by then.
    pub(crate) validate: fn(&Portrait<'_>) -> QvResult<()>,
}

impl SectionInfo {
    /// The tag as its four ASCII bytes.
    pub const fn name(&self) -> [u8; 4] {
        self.tag.to_le_bytes()
    }
}

/// A tag from its four ASCII bytes.
pub const fn fourcc(s: &[u8; 4]) -> u32 {
    u32::from_le_bytes(*s)
}

/// Every section this player knows, in the order the writer lays them out and the
/// reader validates them (a later section may rely on an earlier one).
pub const REGISTRY: [SectionInfo; 27] = [
    meta::INFO,
    rest::INFO,
    basis::INFO,
    basis::BLOCKED_INFO,
    forces::INFO,
    excitations::INFO,
    irfs::INFO,
    starts::INFO,
    trajectory::INFO,
    velocities::INFO,
    scales::INFO,
    names::INFO,
    triangles::INFO,
    normal_basis::INFO,
    bounds::INFO,
    lookup_index::INFO,
    transport::INFO,
    strengths::INFO,
    transfer::INFO,
    mixes::INFO,
    materials::INFO,
    attributes::NORMALS_INFO,
    attributes::TANGENTS_INFO,
    attributes::TEXCOORDS_INFO,
    attributes::COLORS_INFO,
    ring::INFO,
    hits::INFO,
];

/// Number of registered sections (slots in a `Portrait`).
pub const COUNT: usize = REGISTRY.len();

/// Registry position of `tag`, or `None` for a tag this player does not know.
pub const fn slot_of(tag: u32) -> Option<usize> {
    let mut i = 0;
    while i < COUNT {
        if REGISTRY[i].tag == tag {
            return Some(i);
        }
        i += 1;
    }
    None
}

/// The registry entry of `tag`.
pub fn info(tag: u32) -> Option<&'static SectionInfo> {
    slot_of(tag).and_then(|i| REGISTRY.get(i))
}

/// Registry position of a registered tag, for the section modules' own constants;
/// a tag missing from `REGISTRY` fails to compile.
#[allow(clippy::panic)] // evaluated only in constants: a missing tag is a compile error
pub(crate) const fn slot(tag: u32) -> usize {
    match slot_of(tag) {
        Some(i) => i,
        None => panic!("section tag missing from sections::REGISTRY"),
    }
}

/// A validation that accepts everything (sections whose layout says it all).
pub(crate) fn no_contents(_: &Portrait<'_>) -> QvResult<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tag_is_registered_once_and_is_ascii() {
        for (i, s) in REGISTRY.iter().enumerate() {
            assert_eq!(slot_of(s.tag), Some(i), "tag {:?} registered twice", s.name());
            assert!(s.name().iter().all(|b| b.is_ascii_uppercase()), "tag {:?}", s.name());
        }
    }
}
