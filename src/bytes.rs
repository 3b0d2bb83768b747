//! Little-endian field reads and typed views of validated sections; every read is checked.

use crate::status::{QvResult, Status};

pub(crate) fn u16_at(bytes: &[u8], offset: usize) -> QvResult<u16> {
    let end = offset.checked_add(2).ok_or(Status::QV_ERROR_MALFORMED)?;
    let b = bytes.get(offset..end).ok_or(Status::QV_ERROR_TRUNCATED)?;
    Ok(u16::from_le_bytes([b[0], b[1]]))
}

pub(crate) fn u32_at(bytes: &[u8], offset: usize) -> QvResult<u32> {
    let end = offset.checked_add(4).ok_or(Status::QV_ERROR_MALFORMED)?;
    let b = bytes.get(offset..end).ok_or(Status::QV_ERROR_TRUNCATED)?;
    Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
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
