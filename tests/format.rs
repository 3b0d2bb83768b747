//! The writer in bake/ and the reader in src/ agree, and the reader refuses every kind
//! of damaged or hostile file with the right code.

use quaver::format::{self, header};
use quaver::{Encoding, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, seal, section_table, PackOptions};
use quaver_bake::synthetic::{synthetic, SplitMix, SyntheticSpec};

fn small_portrait(options: PackOptions) -> Vec<u8> {
    let spec = SyntheticSpec { vertices: 12, reduced_dim: 3, excitations: 2, irfs_per_excitation: 3, samples: 6, ..Default::default() };
    pack::write(&synthetic(&spec).0, &options).expect("pack")
}

/// Every optional section, v1.1 ones included.
fn full_options() -> PackOptions {
    PackOptions::all()
}

fn section_index(bytes: &[u8], name: &str) -> usize {
    section_table(bytes).iter().position(|s| s.0 == name).expect(name)
}

fn open(bytes: &[u8]) -> Result<(), Status> {
    Portrait::open(&AlignedBytes::new(bytes)).map(|_| ())
}

fn section(bytes: &[u8], name: &str) -> (usize, usize) {
    let (_, _, offset, size) = section_table(bytes).into_iter().find(|s| s.0 == name).expect(name);
    (offset as usize, size as usize)
}

#[test]
fn reader_sees_what_the_writer_wrote() {
    let spec = SyntheticSpec::default();
    let (data, _) = synthetic(&spec);
    for encoding in [Encoding::F32, Encoding::F16, Encoding::Fixed16] {
        let bytes = AlignedBytes::new(&pack::write(&data, &full_options().with_encoding(encoding)).unwrap());
        let p = Portrait::open(&bytes).expect("valid portrait");
        let m = p.meta();
        assert_eq!(m.vertex_count as usize, spec.vertices);
        assert_eq!(m.reduced_dim as usize, spec.reduced_dim);
        assert_eq!(m.excitation_count as usize, spec.excitations);
        assert_eq!(m.irf_count as usize, data.irfs.len());
        assert_eq!(m.encoding, encoding);
        assert_eq!(p.rest_positions(), &data.rest_positions[..]);
        assert_eq!(p.basis_rows(0, spec.vertices).unwrap(), &data.basis[..]);
        assert_eq!(p.find_excitation(b"push1"), Err(Status::QV_ERROR_NOT_FOUND));
        assert_eq!(p.find_excitation(data.excitations[1].name.as_bytes()), Ok(1));
        // Every IRF's samples come back within the encoding's rounding.
        let r = spec.reduced_dim;
        let mut row = vec![0.0f32; r];
        for x in 0..m.excitation_count {
            let ex = p.excitation(x).unwrap();
            let originals: Vec<_> = data.irfs.iter().filter(|i| i.entry == pack::Entry::Excitation(x)).collect();
            assert_eq!(ex.irf_count as usize, originals.len());
            for original in &originals {
                // The writer orders each entry's IRFs by start q₀; find this one by its start.
                let j =
                    (ex.irf_first..ex.irf_first + ex.irf_count).find(|&j| p.start_states(j, 1).unwrap() == &original.start[..]).expect("every IRF is stored");
                for (s, want) in original.q.chunks_exact(r).enumerate() {
                    assert!(p.sample(j, s as u32, false, &mut row));
                    for (got, want) in row.iter().zip(want) {
                        let peak = original.q.iter().fold(0.0f32, |a, b| a.max(b.abs()));
                        let tolerance = match encoding {
                            Encoding::F32 => 0.0,
                            Encoding::F16 => want.abs() * 2f32.powi(-11) + 2f32.powi(-24),
                            Encoding::Fixed16 => peak / 32767.0 * 0.5 + 1e-7,
                        };
                        assert!((got - want).abs() <= tolerance, "{encoding:?}: {got} vs {want}");
                    }
                }
            }
        }
    }
}

#[test]
fn writer_is_deterministic_and_leaves_out_what_is_not_asked_for() {
    let full = small_portrait(PackOptions::default());
    assert_eq!(full, small_portrait(PackOptions::default()));
    let lean = small_portrait(PackOptions::none());
    let tags: Vec<String> = section_table(&lean).into_iter().map(|s| s.0).collect();
    assert_eq!(tags, ["META", "REST", "BASI", "FORC", "EXCI", "IRFT", "STRT", "TRAJ"]);
    let p = AlignedBytes::new(&lean);
    let p = Portrait::open(&p).unwrap();
    assert!(!p.has_velocities());
    assert_eq!(p.find_excitation(b"poke0"), Err(Status::QV_ERROR_MISSING_SECTION));
    assert!(lean.len() < full.len());
}

#[test]
fn every_truncated_prefix_is_rejected() {
    let bytes = small_portrait(full_options());
    assert_eq!(open(&bytes), Ok(()));
    for len in 0..bytes.len() {
        // Own, exact-sized allocation per prefix, so an over-read cannot hit valid memory.
        let prefix = AlignedBytes::new(&bytes[..len]);
        let status = Portrait::open(&prefix).err();
        assert_eq!(status, Some(Status::QV_ERROR_TRUNCATED), "prefix of {len} bytes");
    }
    assert_eq!(open(&[]), Err(Status::QV_ERROR_TRUNCATED));
}

#[test]
fn every_single_bit_flip_is_rejected() {
    let bytes = small_portrait(full_options());
    let mut damaged = AlignedBytes::new(&bytes);
    for i in 0..bytes.len() {
        for bit in 0..8 {
            damaged.as_mut_slice()[i] ^= 1 << bit;
            let status = Portrait::open(&damaged).err();
            assert!(status.is_some(), "bit {bit} of byte {i} flipped and still accepted");
            if i >= format::HEADER_SIZE {
                assert_eq!(status, Some(Status::QV_ERROR_CHECKSUM), "byte {i}");
            }
            damaged.as_mut_slice()[i] ^= 1 << bit;
        }
    }
}

#[test]
fn random_bytes_are_rejected() {
    let mut rng = SplitMix(7);
    for n in 0..2000 {
        let len = (rng.next_u64() % 4096) as usize;
        let mut bytes: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        if n % 2 == 0 && len >= 8 {
            bytes[..8].copy_from_slice(&format::MAGIC); // get past the magic half the time
        }
        assert!(open(&bytes).is_err());
    }
}

/// Applies `edit` to a valid portrait, reseals the checksum, and opens it.
fn open_edited(edit: impl FnOnce(&mut Vec<u8>)) -> Result<(), Status> {
    open_edited_from(small_portrait(full_options()), edit)
}

fn open_edited_from(mut bytes: Vec<u8>, edit: impl FnOnce(&mut Vec<u8>)) -> Result<(), Status> {
    edit(&mut bytes);
    seal(&mut bytes);
    open(&bytes)
}

fn put_u32(bytes: &mut [u8], at: usize, value: u32) {
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
}

#[test]
fn structurally_bad_files_with_a_correct_checksum_are_malformed() {
    const MALFORMED: Result<(), Status> = Err(Status::QV_ERROR_MALFORMED);
    assert_eq!(open_edited(|_| {}), Ok(()));
    // An IRF whose samples run past the trajectory.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "IRFT");
            put_u32(b, o, 1 << 30);
        }),
        MALFORMED
    );
    // An IRF with a single sample (no interval to interpolate).
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "IRFT");
            put_u32(b, o + 4, 1);
        }),
        MALFORMED
    );
    // An IRF assigned to a palette entry that does not exist.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "IRFT");
            put_u32(b, o + 8, 99);
        }),
        MALFORMED
    );
    // An excitation that switches to a force that does not exist.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "EXCI");
            put_u32(b, o, 7);
        }),
        MALFORMED
    );
    // An excitation whose IRF range includes another entry's IRFs.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "EXCI");
            put_u32(b, o + 8, 4);
        }),
        MALFORMED
    );
    // Overlapping sections: REST starts inside META.
    assert_eq!(
        open_edited(|b| {
            let at = format::HEADER_SIZE + format::SECTION_ENTRY_SIZE + 8;
            let (meta_offset, _) = section(b, "META");
            b[at..at + 8].copy_from_slice(&(meta_offset as u64 + 16).to_le_bytes());
        }),
        MALFORMED
    );
    // A section that is not 16-byte aligned.
    assert_eq!(
        open_edited(|b| {
            let at = format::HEADER_SIZE + format::SECTION_ENTRY_SIZE * 2 + 8;
            let (o, _) = section(b, "BASI");
            b[at..at + 8].copy_from_slice(&(o as u64 + 4).to_le_bytes());
        }),
        MALFORMED
    );
    // A section running past the end of the file.
    assert_eq!(
        open_edited(|b| {
            let at = format::HEADER_SIZE + 16;
            b[at..at + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
        }),
        MALFORMED
    );
    // A reduced dimension that does not match the section sizes.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "META");
            put_u32(b, o + 4, 4);
        }),
        MALFORMED
    );
    // Counts far beyond the limits.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "META");
            put_u32(b, o, u32::MAX);
        }),
        MALFORMED
    );
    // A name table whose offsets go backwards.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "NAME");
            put_u32(b, o + 4, 100);
        }),
        MALFORMED
    );
    // The same tag twice.
    assert_eq!(
        open_edited(|b| {
            let at = format::HEADER_SIZE + format::SECTION_ENTRY_SIZE;
            b[at..at + 4].copy_from_slice(b"META");
        }),
        MALFORMED
    );
    // A render triangle with a corner past the last vertex (12 vertices, 10 triangles).
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "TRIS");
            put_u32(b, o + 4, 12);
        }),
        MALFORMED
    );
    // Vertex 0's triangle list naming a triangle that does not touch it.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "TRIS");
            put_u32(b, o + 4 * (1 + 30 + 13), 9);
        }),
        MALFORMED
    );
    // A vertex's triangle list out of order (both triangles do have the vertex).
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "TRIS");
            let word = |b: &[u8], k: usize| u32::from_le_bytes(b[o + 4 * k..o + 4 * k + 4].try_into().unwrap()) as usize;
            let (offsets, incident) = (1 + 30, 1 + 30 + 13);
            let vertex = (0..12).find(|&v| word(b, offsets + v + 1) - word(b, offsets + v) >= 2).unwrap();
            let at = incident + word(b, offsets + vertex);
            let (first, second) = (word(b, at), word(b, at + 1));
            put_u32(b, o + 4 * at, second as u32);
            put_u32(b, o + 4 * (at + 1), first as u32);
        }),
        MALFORMED
    );
    // Adjacency offsets that do not end at 3T.
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "TRIS");
            put_u32(b, o + 4 * (1 + 30 + 12), 29);
        }),
        MALFORMED
    );
    // A negative mode extent, and a box whose min exceeds its max (first IRF box).
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "BNDS");
            put_u32(b, o, (-1.0f32).to_bits());
        }),
        MALFORMED
    );
    assert_eq!(
        open_edited(|b| {
            let (o, _) = section(b, "BNDS");
            put_u32(b, o + 4 * (9 + 12), 1e9f32.to_bits());
        }),
        MALFORMED
    );
    // A normal basis one vertex short.
    assert_eq!(
        open_edited(|b| {
            let at = format::HEADER_SIZE + section_index(b, "NBAS") * format::SECTION_ENTRY_SIZE + 16;
            let (_, size) = section(b, "NBAS");
            b[at..at + 8].copy_from_slice(&(size as u64 - 48).to_le_bytes());
        }),
        MALFORMED
    );
    // Extra bytes after the stated end.
    assert_eq!(open_edited(|b| b.extend_from_slice(&[0; 16])), MALFORMED);
}

#[test]
fn strength_families_that_do_not_hold_together_are_malformed() {
    const MALFORMED: Result<(), Status> = Err(Status::QV_ERROR_MALFORMED);
    // Excitation 0 is also baked at strengths 0.5 and 2 (entries 2 and 3). Records
    // (family u32, strength f32) per excitation: 0 heads {0, 2, 3}, 1 is alone.
    let spec = SyntheticSpec { vertices: 6, reduced_dim: 2, excitations: 2, irfs_per_excitation: 2, samples: 4, strengths: &[0.5, 2.0], ..Default::default() };
    let bytes = pack::write(&synthetic(&spec).0, &full_options()).expect("pack");
    let edit_record = |entry: usize, field: usize, value: u32| {
        open_edited_from(bytes.clone(), move |b| {
            let (o, _) = section(b, "STRN");
            put_u32(b, o + 8 * entry + 4 * field, value);
        })
    };
    assert_eq!(edit_record(2, 0, 9), MALFORMED, "family past the palette");
    assert_eq!(edit_record(2, 0, 3), MALFORMED, "family whose head is not its own family");
    assert_eq!(edit_record(2, 0, 1), MALFORMED, "family of another force");
    assert_eq!(edit_record(3, 1, 0.5f32.to_bits()), MALFORMED, "two entries at one strength");
    assert_eq!(edit_record(3, 1, 0.0f32.to_bits()), MALFORMED, "strength zero");
    assert_eq!(edit_record(3, 1, (-2.0f32).to_bits()), MALFORMED, "negative strength");
    assert_eq!(edit_record(3, 1, f32::NAN.to_bits()), Err(Status::QV_ERROR_NOT_FINITE), "NaN strength");
    assert_eq!(edit_record(3, 1, 3.0f32.to_bits()), Ok(()), "another distinct strength is fine");
}

#[test]
fn transfer_sections_with_bad_shapes_are_malformed() {
    const MALFORMED: Result<(), Status> = Err(Status::QV_ERROR_MALFORMED);
    let bytes = small_portrait(full_options());
    let edit_header = |field: usize, value: u32| {
        open_edited_from(bytes.clone(), move |b| {
            let (o, _) = section(b, "XFER");
            put_u32(b, o + 4 * field, value);
        })
    };
    assert_eq!(edit_header(0, 2), MALFORMED, "2 channels");
    assert_eq!(edit_header(0, 1), MALFORMED, "1 channel: the arrays no longer fit");
    assert_eq!(edit_header(1, 0), MALFORMED, "rank 0");
    assert_eq!(edit_header(1, 65), MALFORMED, "rank past MAX_RANK");
    assert_eq!(edit_header(1, 3), MALFORMED, "rank 3: the arrays no longer fit");
    assert_eq!(edit_header(2, 3), MALFORMED, "order 3");
    assert_eq!(edit_header(2, 1), MALFORMED, "order 1: the map no longer fits");
    assert_eq!(edit_header(3, 1), MALFORMED, "reserved word set");
    for nan_at in [16, 16 + 4 * 3, 16 + 4 * (3 + 4 * 12 + 5)] {
        let edited = open_edited_from(bytes.clone(), move |b| {
            let (o, _) = section(b, "XFER");
            put_u32(b, o + nan_at, f32::NAN.to_bits());
        });
        assert_eq!(edited, Err(Status::QV_ERROR_NOT_FINITE), "NaN at byte {nan_at} of XFER");
    }
}

#[test]
fn non_finite_floats_are_rejected() {
    const NOT_FINITE: Result<(), Status> = Err(Status::QV_ERROR_NOT_FINITE);
    for (name, nan_at) in [("REST", 4), ("BASI", 8), ("STRT", 0), ("TRAJ", 12), ("TVEL", 0), ("BNDS", 0), ("BNDS", 40), ("NBAS", 0), ("NBAS", 200)] {
        let edit = |b: &mut Vec<u8>| {
            let (o, _) = section(b, name);
            put_u32(b, o + nan_at, f32::NAN.to_bits());
        };
        assert_eq!(open_edited(edit), NOT_FINITE, "NaN in {name}");
        let edit = |b: &mut Vec<u8>| {
            let (o, _) = section(b, name);
            put_u32(b, o + nan_at, f32::INFINITY.to_bits());
        };
        assert_eq!(open_edited(edit), NOT_FINITE, "inf in {name}");
    }
    let edit = |b: &mut Vec<u8>| {
        let (o, _) = section(b, "META");
        put_u32(b, o + 24, f32::NAN.to_bits());
    };
    assert_eq!(open_edited(edit), NOT_FINITE, "NaN sample dt");
    // Finite but absurd: past the plausibility bound.
    let edit = |b: &mut Vec<u8>| {
        let (o, _) = section(b, "BASI");
        put_u32(b, o, 1e30f32.to_bits());
    };
    assert_eq!(open_edited(edit), Err(Status::QV_ERROR_MALFORMED));
}

#[test]
fn unknown_sections_follow_their_required_flag() {
    // Retag the optional names section as an unknown optional one: still opens.
    let retag = |flags: u32| {
        move |b: &mut Vec<u8>| {
            let table = section_table(b);
            let i = table.iter().position(|s| s.0 == "NAME").unwrap();
            let at = format::HEADER_SIZE + i * format::SECTION_ENTRY_SIZE;
            b[at..at + 4].copy_from_slice(b"ZZZZ");
            put_u32(b, at + 4, flags);
        }
    };
    assert_eq!(open_edited(retag(0)), Ok(()));
    assert_eq!(open_edited(retag(format::FLAG_REQUIRED)), Err(Status::QV_ERROR_UNSUPPORTED_FEATURE));
    // Unknown flag bits are malformed.
    assert_eq!(open_edited(retag(2)), Err(Status::QV_ERROR_MALFORMED));
}

#[test]
fn header_fields_get_their_own_codes() {
    let bytes = small_portrait(PackOptions::default());
    let mut b = bytes.clone();
    b[0] = b'X';
    assert_eq!(open(&b), Err(Status::QV_ERROR_BAD_MAGIC));
    let mut b = bytes.clone();
    b[header::MAJOR] = 2;
    assert_eq!(open(&b), Err(Status::QV_ERROR_UNSUPPORTED_VERSION));
    // A newer minor version of the same major still opens.
    let mut b = bytes.clone();
    b[header::MINOR] = 9;
    seal(&mut b);
    assert_eq!(open(&b), Ok(()));
    let mut b = bytes.clone();
    b[header::CHECKSUM] ^= 1;
    assert_eq!(open(&b), Err(Status::QV_ERROR_CHECKSUM));
    // Misaligned start.
    let mut shifted = AlignedBytes::new(&[&[0u8][..], &bytes].concat());
    assert_eq!(Portrait::open(&shifted.as_mut_slice()[1..]).err(), Some(Status::QV_ERROR_MISALIGNED));
}
