//! The C ABI's answers about versions and contents: which library this is, which format
//! version a portrait is, and which sections it holds (and whether this build reads
//! them), so a tool or an engine's importer can say what a portrait can do.

use super::{out_slice, portrait, qv_portrait, status_of};
use crate::status::{qv_status, Status};

/// The library version this header describes (`qv_version()` is the linked library's:
/// (QV_VERSION_MAJOR << 22) | (QV_VERSION_MINOR << 12) | QV_VERSION_PATCH).
pub const QV_VERSION_MAJOR: u32 = 0;
pub const QV_VERSION_MINOR: u32 = 1;
pub const QV_VERSION_PATCH: u32 = 0;

/// The portrait format major this library reads, and the highest minor it knows.
pub const QV_FORMAT_MAJOR: u32 = 1;
pub const QV_FORMAT_MINOR: u32 = 10;

/// One entry of a portrait's section table.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct qv_section_info {
    /// Four ASCII characters (docs/FORMAT.md), not NUL-terminated.
    pub tag: [u8; 4],
    /// 1 when readers that do not know it must refuse the portrait.
    pub required: u32,
    /// 1 when this build of the library reads it (0: unknown to it, or left out of the
    /// build by a Cargo feature; an optional section is then skipped).
    pub read: u32,
    /// The format minor that introduced it (0 when unknown to this library).
    pub minor: u32,
    /// Its size in bytes.
    pub size: u64,
}

/// The format version a portrait is stamped with: 1.minor.
///
/// # Safety
/// `p` is NULL or an open portrait; `major` and `minor` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_format_version(p: *const qv_portrait, major: *mut u32, minor: *mut u32) -> qv_status {
    if major.is_null() || minor.is_null() {
        return qv_status::QV_ERROR_NULL_POINTER;
    }
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.map(|p| {
        // SAFETY: both are non-null and writable per the contract.
        unsafe {
            major.write(crate::format::VERSION_MAJOR as u32);
            minor.write(p.format_minor() as u32);
        }
    });
    status_of(result)
}

/// How many sections the portrait holds.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_section_count(p: *const qv_portrait, out: *mut u32) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = p.section_count();
        Ok(())
    });
    status_of(result)
}

/// Section `index` of the portrait, in the order of its table (see `qv_section_info`).
/// QV_ERROR_OUT_OF_RANGE for an index ≥ `qv_portrait_section_count`.
///
/// # Safety
/// `p` is NULL or an open portrait; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn qv_portrait_section(p: *const qv_portrait, index: u32, out: *mut qv_section_info) -> qv_status {
    // SAFETY: forwarded contract.
    let result = unsafe { portrait(p) }.and_then(|p| {
        let (tag, flags, size) = p.section_entry(index).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        let known = crate::sections::info(tag);
        let info = qv_section_info {
            tag: tag.to_le_bytes(),
            required: flags & crate::format::FLAG_REQUIRED,
            read: known.is_some_and(|i| i.built) as u32,
            minor: known.map_or(0, |i| i.minor as u32),
            size,
        };
        // SAFETY: `out` is NULL or writable per the contract.
        unsafe { out_slice(out, 1, 1) }?[0] = info;
        Ok(())
    });
    status_of(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header's version macros are the crate's version, and the format minor the
    /// highest this library's registry knows.
    #[test]
    fn the_version_macros_say_what_this_build_is() {
        let parse = |s: &str| s.parse::<u32>().unwrap();
        assert_eq!(
            (QV_VERSION_MAJOR, QV_VERSION_MINOR, QV_VERSION_PATCH),
            (parse(env!("CARGO_PKG_VERSION_MAJOR")), parse(env!("CARGO_PKG_VERSION_MINOR")), parse(env!("CARGO_PKG_VERSION_PATCH")))
        );
        assert_eq!(crate::VERSION, (QV_VERSION_MAJOR << 22) | (QV_VERSION_MINOR << 12) | QV_VERSION_PATCH);
        assert_eq!(QV_FORMAT_MAJOR, crate::format::VERSION_MAJOR as u32);
        assert_eq!(QV_FORMAT_MINOR, crate::sections::REGISTRY.iter().map(|i| i.minor as u32).max().unwrap());
    }
}
