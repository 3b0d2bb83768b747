//! Little-endian field reads and typed views of validated sections; every read is checked.

pub(crate) use crate::format::RECORD_SIZE;
use crate::status::{QvResult, Status};

const MALFORMED: Status = Status::QV_ERROR_MALFORMED;

fn to_usize(v: u64) -> QvResult<usize> {
    usize::try_from(v).map_err(|_| MALFORMED)
}

/// The product of `factors` (a byte size) as usize, or malformed on overflow.
pub(crate) fn product(factors: &[u64]) -> QvResult<usize> {
    let mut p: u64 = 1;
    for &f in factors {
        p = p.checked_mul(f).ok_or(MALFORMED)?;
    }
    to_usize(p)
}

/// The section's bytes if it is present and exactly `size` long, else malformed.
pub(crate) fn exact(section: Option<&[u8]>, size: usize) -> QvResult<&[u8]> {
    match section {
        Some(s) if s.len() == size => Ok(s),
        _ => Err(MALFORMED),
    }
}

/// Record `index` of a table of four-u32 records.
pub(crate) fn record(table: &[u32], index: u32) -> Option<[u32; 4]> {
    let start = (index as usize).checked_mul(4)?;
    match table.get(start..start.checked_add(4)?)? {
        &[a, b, c, d] => Some([a, b, c, d]),
        _ => None,
    }
}

pub(crate) fn u16_at(bytes: &[u8], offset: usize) -> QvResult<u16> {
    let end = offset.checked_add(2).ok_or(Status::QV_ERROR_MALFORMED)?;
    match bytes.get(offset..end) {
        Some(&[a, b]) => Ok(u16::from_le_bytes([a, b])),
        _ => Err(Status::QV_ERROR_TRUNCATED),
    }
}

pub(crate) fn u32_at(bytes: &[u8], offset: usize) -> QvResult<u32> {
    let end = offset.checked_add(4).ok_or(Status::QV_ERROR_MALFORMED)?;
    match bytes.get(offset..end) {
        Some(&[a, b, c, d]) => Ok(u32::from_le_bytes([a, b, c, d])),
        _ => Err(Status::QV_ERROR_TRUNCATED),
    }
}

pub(crate) fn u64_at(bytes: &[u8], offset: usize) -> QvResult<u64> {
    let lo = u32_at(bytes, offset)? as u64;
    let hi = u32_at(bytes, offset.checked_add(4).ok_or(Status::QV_ERROR_MALFORMED)?)? as u64;
    Ok(lo | (hi << 32))
}

pub(crate) fn f32_at(bytes: &[u8], offset: usize) -> QvResult<f32> {
    u32_at(bytes, offset).map(f32::from_bits)
}

// The typed views below reinterpret aligned little-endian bytes in place. Every bit
// pattern is a valid u16/u32/f32, and bytemuck checks alignment and length, so the only
// assumption is the byte order, which the crate root enforces at compile time.

pub(crate) fn f32s(bytes: &[u8]) -> QvResult<&[f32]> {
    bytemuck::try_cast_slice(bytes).map_err(|_| Status::QV_ERROR_MALFORMED)
}

pub(crate) fn u32s(bytes: &[u8]) -> QvResult<&[u32]> {
    bytemuck::try_cast_slice(bytes).map_err(|_| Status::QV_ERROR_MALFORMED)
}

pub(crate) fn u16s(bytes: &[u8]) -> QvResult<&[u16]> {
    bytemuck::try_cast_slice(bytes).map_err(|_| Status::QV_ERROR_MALFORMED)
}

/// IEEE binary16 to binary32, exact for every input (subnormals included).
pub(crate) fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h as u32) & 0x8000) << 16;
    let exp = ((h >> 10) & 0x1F) as u32;
    let mant = (h & 0x3FF) as u32;
    let bits = match (exp, mant) {
        (0, 0) => sign,
        (0, m) => {
            // Subnormal: normalise the mantissa.
            let shift = m.leading_zeros() - 21; // bring the top set bit to bit 10
            let m = (m << shift) & 0x3FF;
            let e = 127 - 15 + 1 - shift;
            sign | (e << 23) | (m << 13)
        }
        (0x1F, m) => sign | 0x7F80_0000 | (m << 13),
        (e, m) => sign | ((e + 127 - 15) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::f16_to_f32;

    #[test]
    fn f16_decodes_known_values() {
        assert_eq!(f16_to_f32(0x3C00), 1.0);
        assert_eq!(f16_to_f32(0xC000), -2.0);
        assert_eq!(f16_to_f32(0x7BFF), 65504.0);
        assert_eq!(f16_to_f32(0x0001), 2.0f32.powi(-24));
        assert_eq!(f16_to_f32(0x03FF), 1023.0 * 2.0f32.powi(-24));
        assert!(f16_to_f32(0x7C00).is_infinite());
        assert!(f16_to_f32(0x7E00).is_nan());
    }
}
