//! Opening a portrait blob (docs/FORMAT.md): the header, the section table, the layout of
//! the required sections, then every registered section's validation. After `open`
//! accepts the bytes, every accessor is a bounds-checked slice read.

use crate::bytes::{u16_at, u32_at, u64_at};
use crate::format::{self, header};
use crate::sections::{self, Unbuilt, MALFORMED, REGISTRY};
use crate::status::{QvResult, Status};

pub use crate::sections::{Excitation, Irf, Meta, Portrait, MAX_STORED_MAGNITUDE};

/// How much `parse` checks.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Depth {
    /// Everything: checksum, every count, index and float. For untrusted bytes.
    Full,
    /// Header, section table and the required sections' sizes only: rebuilds the view of
    /// bytes that `Full` already accepted (the C ABI hands out the bytes themselves as
    /// the handle).
    Layout,
}

impl<'a> Portrait<'a> {
    /// Validates untrusted bytes completely. After `Ok`, no accessor can fail on them.
    /// `bytes` must start on a `SECTION_ALIGNMENT` boundary and be exactly the portrait.
    pub fn open(bytes: &'a [u8]) -> QvResult<Self> {
        Self::parse(bytes, Depth::Full)
    }

    /// Rebuilds the view of bytes `open` accepted earlier, checking only the layout.
    /// Safe on any bytes (it never reads out of bounds) but, unlike `open`, it does not
    /// prove the contents consistent; the player's reads stay bounds-checked regardless.
    pub fn reopen(bytes: &'a [u8]) -> QvResult<Self> {
        Self::parse(bytes, Depth::Layout)
    }

    /// Length of the portrait that starts at `bytes`, read from its header
    /// (for callers that hold only the start of an already validated portrait).
    pub fn stated_size(head: &[u8]) -> QvResult<u64> {
        u64_at(head, header::TOTAL_SIZE)
    }

    fn parse(bytes: &'a [u8], depth: Depth) -> QvResult<Self> {
        use crate::sections::{basis, excitations, forces, irfs, meta, rest, scales, starts, trajectory, velocities};
        check_header(bytes, depth)?;
        let slots = read_section_table(bytes)?;
        let at = |tag: u32| sections::slot_of(tag).and_then(|i| slots.get(i).copied().flatten());
        let m = meta::read(at(meta::TAG).ok_or(MALFORMED)?)?;
        let (forces, force_rest) = forces::layout(at(forces::TAG), &m)?;
        let portrait = Portrait {
            bytes,
            meta: m,
            slots,
            rest: rest::layout(at(rest::TAG), &m)?,
            basis: basis::layout(at(basis::TAG), at(basis::BLOCKED_TAG), &m)?,
            forces,
            force_rest,
            excitations: excitations::layout(at(excitations::TAG), &m)?,
            irfs: irfs::layout(at(irfs::TAG), &m)?,
            starts: starts::layout(at(starts::TAG), &m)?,
            trajectory: trajectory::layout(at(trajectory::TAG), &m)?,
            velocities: match at(velocities::TAG) {
                Some(b) => Some(trajectory::layout(Some(b), &m)?),
                None => None,
            },
            scales: scales::layout(at(scales::TAG), &m)?,
        };
        if depth == Depth::Full {
            for (info, slot) in REGISTRY.iter().zip(portrait.slots) {
                if slot.is_some() && info.built {
                    (info.validate)(&portrait)?;
                }
            }
        }
        Ok(portrait)
    }
}

fn check_header(bytes: &[u8], depth: Depth) -> QvResult<()> {
    if (bytes.as_ptr() as usize) % format::SECTION_ALIGNMENT != 0 {
        return Err(Status::QV_ERROR_MISALIGNED);
    }
    let magic_len = format::MAGIC.len().min(bytes.len());
    if bytes.get(..magic_len) != format::MAGIC.get(..magic_len) {
        return Err(Status::QV_ERROR_BAD_MAGIC);
    }
    if bytes.len() < format::HEADER_SIZE {
        return Err(Status::QV_ERROR_TRUNCATED);
    }
    if u16_at(bytes, header::MAJOR)? != format::VERSION_MAJOR {
        return Err(Status::QV_ERROR_UNSUPPORTED_VERSION);
    }
    let total = u64_at(bytes, header::TOTAL_SIZE)?;
    if (bytes.len() as u64) < total {
        return Err(Status::QV_ERROR_TRUNCATED);
    }
    if (bytes.len() as u64) > total || u32_at(bytes, header::CHECKSUM_ALGORITHM)? != format::CHECKSUM_CRC32C {
        return Err(MALFORMED);
    }
    if depth == Depth::Full && format::portrait_checksum(bytes).ok_or(MALFORMED)? != u32_at(bytes, header::CHECKSUM)? {
        return Err(Status::QV_ERROR_CHECKSUM);
    }
    let header_size = u32_at(bytes, header::HEADER_SIZE)? as usize;
    if header_size < format::HEADER_SIZE || header_size % format::SECTION_ALIGNMENT != 0 || u32_at(bytes, header::FLAGS)? != 0 {
        return Err(MALFORMED);
    }
    Ok(())
}

impl Portrait<'_> {
    /// The format version 1.minor the portrait is stamped with.
    pub fn format_minor(&self) -> u16 {
        u16_at(self.bytes, header::MINOR).unwrap_or(0)
    }

    /// Entries of its section table.
    pub fn section_count(&self) -> u32 {
        u32_at(self.bytes, header::SECTION_COUNT).unwrap_or(0)
    }

    /// Entry `index` of its section table: (tag, flags, size in bytes); `None` past the
    /// last (the table was checked on open).
    pub fn section_entry(&self, index: u32) -> Option<(u32, u32, u64)> {
        if index >= self.section_count() {
            return None;
        }
        let table = usize::try_from(u64_at(self.bytes, header::SECTION_TABLE_OFFSET).ok()?).ok()?;
        let at = table.checked_add((index as usize).checked_mul(format::SECTION_ENTRY_SIZE)?)?;
        Some((u32_at(self.bytes, at).ok()?, u32_at(self.bytes, at + 4).ok()?, u64_at(self.bytes, at + 16).ok()?))
    }
}

/// Each registered section's bytes by registry position. Unknown optional sections are
/// skipped; an unknown required one, or a known one this build refuses to do without,
/// is `UNSUPPORTED_FEATURE`.
fn read_section_table(bytes: &[u8]) -> QvResult<[Option<&[u8]>; sections::COUNT]> {
    let to_usize = |v: u64| usize::try_from(v).map_err(|_| MALFORMED);
    let header_size = u32_at(bytes, header::HEADER_SIZE)? as u64;
    let count = u32_at(bytes, header::SECTION_COUNT)?;
    let table = u64_at(bytes, header::SECTION_TABLE_OFFSET)?;
    if count > format::MAX_SECTIONS || table < header_size || table % format::SECTION_ALIGNMENT as u64 != 0 {
        return Err(MALFORMED);
    }
    let table = to_usize(table)?;
    let table_end = table.checked_add(count as usize * format::SECTION_ENTRY_SIZE).ok_or(MALFORMED)?;
    if table_end > bytes.len() {
        return Err(MALFORMED);
    }
    let mut slots = [None; sections::COUNT];
    let mut previous_end = table_end;
    for i in 0..count as usize {
        let at = table + i * format::SECTION_ENTRY_SIZE;
        let tag = u32_at(bytes, at)?;
        let flags = u32_at(bytes, at + 4)?;
        let offset = to_usize(u64_at(bytes, at + 8)?)?;
        let size = to_usize(u64_at(bytes, at + 16)?)?;
        let reserved = u64_at(bytes, at + 24)?;
        let end = offset.checked_add(size).ok_or(MALFORMED)?;
        if flags & !format::FLAG_REQUIRED != 0 || reserved != 0 || offset % format::SECTION_ALIGNMENT != 0 || offset < previous_end || end > bytes.len() {
            return Err(MALFORMED);
        }
        previous_end = end;
        let body = bytes.get(offset..end).ok_or(MALFORMED)?;
        match sections::slot_of(tag) {
            Some(slot) => {
                let info = REGISTRY.get(slot).ok_or(MALFORMED)?;
                if !info.built && info.unbuilt == Unbuilt::Refuse {
                    return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
                }
                let entry = slots.get_mut(slot).ok_or(MALFORMED)?;
                if entry.replace(body).is_some() {
                    return Err(MALFORMED); // each tag at most once
                }
            }
            None if flags & format::FLAG_REQUIRED != 0 => return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE),
            None => {} // unknown optional section: skipped
        }
    }
    Ok(slots)
}
