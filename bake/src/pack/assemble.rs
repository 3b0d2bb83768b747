//! The container: header, section table, 16-aligned sections, checksum.

use quaver::format::{self, header};

use super::Section;

fn pad_to_alignment(out: &mut Vec<u8>) {
    out.resize(out.len().next_multiple_of(format::SECTION_ALIGNMENT), 0);
}

/// The format minor that gave `META` its up axis.
const UP_AXIS_MINOR: u16 = 9;

/// Header (stamped with format version 1.minor, the highest minor among `sections`, and
/// at least 9 when `META` holds an up axis other than +Z), section table, sections (each
/// 16-aligned, zero padding), checksum.
pub fn assemble(sections: &[Section]) -> Vec<u8> {
    use quaver::sections::meta;
    let up_field = |s: &Section| s.bytes.get(meta::field::UP_AXIS..meta::field::UP_AXIS + 4).is_some_and(|w| w != [0; 4]);
    let up = sections.iter().any(|s| s.tag == meta::TAG && up_field(s));
    let minor = sections.iter().filter_map(|s| quaver::sections::info(s.tag)).map(|i| i.minor).chain(up.then_some(UP_AXIS_MINOR)).max().unwrap_or(0);
    let table_offset = format::HEADER_SIZE;
    let mut out = vec![0u8; table_offset + sections.len() * format::SECTION_ENTRY_SIZE];
    pad_to_alignment(&mut out);
    let mut entries = Vec::new();
    for s in sections {
        let offset = out.len();
        out.extend_from_slice(&s.bytes);
        pad_to_alignment(&mut out);
        entries.push((s.tag, s.flags, offset as u64, s.bytes.len() as u64));
    }
    for (i, (tag, flags, offset, size)) in entries.into_iter().enumerate() {
        let at = table_offset + i * format::SECTION_ENTRY_SIZE;
        out[at..at + 4].copy_from_slice(&tag.to_le_bytes());
        out[at + 4..at + 8].copy_from_slice(&flags.to_le_bytes());
        out[at + 8..at + 16].copy_from_slice(&offset.to_le_bytes());
        out[at + 16..at + 24].copy_from_slice(&size.to_le_bytes());
    }
    let total = out.len() as u64;
    out[header::MAGIC..header::MAGIC + 8].copy_from_slice(&format::MAGIC);
    out[header::MAJOR..header::MAJOR + 2].copy_from_slice(&format::VERSION_MAJOR.to_le_bytes());
    out[header::MINOR..header::MINOR + 2].copy_from_slice(&minor.to_le_bytes());
    out[header::HEADER_SIZE..header::HEADER_SIZE + 4].copy_from_slice(&(format::HEADER_SIZE as u32).to_le_bytes());
    out[header::TOTAL_SIZE..header::TOTAL_SIZE + 8].copy_from_slice(&total.to_le_bytes());
    out[header::CHECKSUM_ALGORITHM..header::CHECKSUM_ALGORITHM + 4].copy_from_slice(&format::CHECKSUM_CRC32C.to_le_bytes());
    out[header::SECTION_COUNT..header::SECTION_COUNT + 4].copy_from_slice(&(sections.len() as u32).to_le_bytes());
    out[header::SECTION_TABLE_OFFSET..header::SECTION_TABLE_OFFSET + 8].copy_from_slice(&(table_offset as u64).to_le_bytes());
    seal(&mut out);
    out
}

/// Recomputes the checksum of a portrait in place (tests use it to build files that are
/// structurally bad but pass the checksum). Does nothing to bytes shorter than a header.
pub fn seal(bytes: &mut [u8]) {
    if let Some(crc) = format::portrait_checksum(bytes) {
        bytes[header::CHECKSUM..header::CHECKSUM + 4].copy_from_slice(&crc.to_le_bytes());
    }
}

/// Where each section lies: (tag as text, flags, offset, size), for `quaver inspect`
/// and for tests. Reads only the section table; entries past the end of `bytes` are
/// left out.
pub fn section_table(bytes: &[u8]) -> Vec<(String, u32, u64, u64)> {
    let word = |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    let dword = |at: usize| Some(word(at)? as u64 | (word(at + 4)? as u64) << 32);
    let (Some(count), Some(table)) = (word(header::SECTION_COUNT), dword(header::SECTION_TABLE_OFFSET)) else { return Vec::new() };
    (0..count as usize)
        .map_while(|i| {
            let at = table as usize + i * format::SECTION_ENTRY_SIZE;
            let tag = String::from_utf8_lossy(bytes.get(at..at + 4)?).into_owned();
            Some((tag, word(at + 4)?, dword(at + 8)?, dword(at + 16)?))
        })
        .collect()
}

/// The same portrait without section `tag` (re-laid out, resealed, the minor stamped
/// anew); unchanged when it has no such section. `bytes` must be a valid portrait.
pub fn without_section(bytes: &[u8], tag: u32) -> Vec<u8> {
    let sections: Vec<Section> = section_table(bytes)
        .into_iter()
        .filter(|(name, ..)| name.as_bytes() != tag.to_le_bytes())
        .filter_map(|(name, flags, offset, size)| {
            let body = bytes.get(offset as usize..(offset + size) as usize)?;
            let tag = u32::from_le_bytes(name.as_bytes().try_into().ok()?);
            Some(Section { tag, flags, bytes: body.to_vec() })
        })
        .collect();
    assemble(&sections)
}
