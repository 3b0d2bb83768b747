//! The render asset through the C ABI (format v1.9): an engine builds the artist's mesh
//! from the portrait alone (primitives, material names, UV sets, rest normals, tangents,
//! colours, the up axis) and shades it with ring frames; every call checks its
//! arguments, writes nothing on failure, and a damaged section is refused on open.

use quaver::ffi::*;
use quaver::qv_status;
use quaver::sections::{attributes, materials, meta::UpAxis, ring};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, seal, section_table, PackOptions, PortraitData};
use quaver_bake::synthetic::{synthetic, SyntheticSpec};

fn data(render: bool) -> PortraitData {
    synthetic(&SyntheticSpec { vertices: 20, reduced_dim: 3, excitations: 2, irfs_per_excitation: 2, samples: 6, render, ..Default::default() }).0
}

fn packed(d: &PortraitData) -> AlignedBytes {
    AlignedBytes::new(&pack::write(d, &PackOptions::all()).unwrap())
}

fn open(bytes: &[u8]) -> Result<*const qv_portrait, qv_status> {
    let mut p = std::ptr::null();
    // SAFETY: `bytes` is alive for the call and the test.
    match unsafe { qv_portrait_open(bytes.as_ptr().cast(), bytes.len(), &mut p) } {
        qv_status::QV_OK => Ok(p),
        s => Err(s),
    }
}

#[test]
fn an_engine_reads_the_render_mesh_from_the_portrait_alone() {
    let d = data(true);
    let render = d.render.clone().unwrap();
    let bytes = packed(&d);
    let p = open(&bytes).unwrap();
    // SAFETY: `p` is open; every output is a local of the right size.
    unsafe {
        let mut count = 0u32;
        assert_eq!(qv_portrait_primitive_count(p, &mut count), qv_status::QV_OK);
        assert_eq!(count, 2);
        for (i, want) in render.primitives.iter().enumerate() {
            let mut prim = qv_primitive::default();
            assert_eq!(qv_portrait_primitive(p, i as u32, &mut prim), qv_status::QV_OK);
            assert_eq!(
                (prim.first_triangle, prim.triangle_count, prim.first_vertex, prim.vertex_count, prim.material),
                (want.first_triangle, want.triangle_count, want.first_vertex, want.vertex_count, want.material.unwrap())
            );
            let (mut name, mut len) = (std::ptr::null(), 0usize);
            assert_eq!(qv_portrait_material_name(p, prim.material, &mut name, &mut len), qv_status::QV_OK);
            assert_eq!(std::slice::from_raw_parts(name.cast::<u8>(), len), render.material_names[i].as_bytes());
        }
        let mut untouched = qv_primitive { first_triangle: 7, ..Default::default() };
        assert_eq!(qv_portrait_primitive(p, 2, &mut untouched), qv_status::QV_ERROR_OUT_OF_RANGE);
        assert_eq!(untouched.first_triangle, 7, "written on failure");
        let (mut name, mut len) = (std::ptr::null(), 0usize);
        assert_eq!(qv_portrait_material_name(p, 2, &mut name, &mut len), qv_status::QV_ERROR_OUT_OF_RANGE);
        // Attributes point at the values the asset gave, to the bit.
        let view = |kind: u32, set: u32| {
            let mut a = std::mem::MaybeUninit::<qv_attribute>::uninit();
            match qv_portrait_attribute(p, kind, set, a.as_mut_ptr()) {
                qv_status::QV_OK => {
                    let a = a.assume_init();
                    Ok(std::slice::from_raw_parts(a.data, (a.components * a.vertex_count) as usize).to_vec())
                }
                s => Err(s),
            }
        };
        let flat3 = |v: &Vec<[f32; 3]>| v.iter().flatten().copied().collect::<Vec<f32>>();
        let flat4 = |v: &Vec<[f32; 4]>| v.iter().flatten().copied().collect::<Vec<f32>>();
        assert_eq!(view(QV_ATTRIBUTE_NORMAL, 0), Ok(flat3(render.normals.as_ref().unwrap())));
        assert_eq!(view(QV_ATTRIBUTE_TANGENT, 0), Ok(flat4(render.tangents.as_ref().unwrap())));
        assert_eq!(view(QV_ATTRIBUTE_COLOR, 0), Ok(flat4(render.colors.as_ref().unwrap())));
        for set in 0..2 {
            assert_eq!(view(QV_ATTRIBUTE_TEXCOORD, set), Ok(render.texcoords[set as usize].iter().flatten().copied().collect()));
        }
        assert_eq!(view(QV_ATTRIBUTE_TEXCOORD, 2), Err(qv_status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(view(QV_ATTRIBUTE_NORMAL, 1), Err(qv_status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(view(4, 0), Err(qv_status::QV_ERROR_OUT_OF_RANGE));
        let mut sets = 0u32;
        assert_eq!(qv_portrait_texcoord_sets(p, &mut sets), qv_status::QV_OK);
        assert_eq!(sets, 2);
        let mut up = [0.0f32; 3];
        assert_eq!(qv_portrait_up_axis(p, up.as_mut_ptr(), 2), qv_status::QV_ERROR_BUFFER_TOO_SMALL);
        assert_eq!(up, [0.0; 3]);
        assert_eq!(qv_portrait_up_axis(p, up.as_mut_ptr(), 3), qv_status::QV_OK);
        assert_eq!(up, UpAxis::PosY.vector());
        // The ring, and frames from this frame's positions.
        let mut r = std::mem::MaybeUninit::<qv_ring>::uninit();
        assert_eq!(qv_portrait_ring(p, r.as_mut_ptr()), qv_status::QV_OK);
        let r = r.assume_init();
        assert_eq!((r.vertex_count, std::slice::from_raw_parts(r.offsets, 21)[20]), (20, r.pair_count));
        let size = qv_player_memory_size(p);
        let mut memory = vec![0u128; size.div_ceil(16)];
        let mut player = std::ptr::null_mut();
        assert_eq!(qv_player_init(p, memory.as_mut_ptr().cast(), size, &mut player), qv_status::QV_OK);
        assert_eq!(qv_player_excite(player, 1), qv_status::QV_OK);
        assert_eq!(qv_player_advance(player, 0.05), qv_status::QV_OK);
        let mut xyz = vec![0.0f32; 60];
        assert_eq!(qv_player_positions(player, 0, 20, xyz.as_mut_ptr(), xyz.len()), qv_status::QV_OK);
        let (mut n, mut t) = (vec![9.0f32; 60], vec![9.0f32; 80]);
        assert_eq!(qv_player_frames(player, xyz.as_ptr(), 59, 0, 20, n.as_mut_ptr(), n.len(), t.as_mut_ptr(), t.len()), qv_status::QV_ERROR_BUFFER_TOO_SMALL);
        assert_eq!(qv_player_frames(player, xyz.as_ptr(), 60, 0, 20, n.as_mut_ptr(), n.len(), t.as_mut_ptr(), 79), qv_status::QV_ERROR_BUFFER_TOO_SMALL);
        assert!(n.iter().chain(&t).all(|&x| x == 9.0), "written on failure");
        assert_eq!(qv_player_frames(player, std::ptr::null(), 60, 0, 20, n.as_mut_ptr(), n.len(), t.as_mut_ptr(), t.len()), qv_status::QV_ERROR_NULL_POINTER);
        assert_eq!(qv_player_frames(player, xyz.as_ptr(), 60, 0, 20, n.as_mut_ptr(), n.len(), t.as_mut_ptr(), t.len()), qv_status::QV_OK);
        for v in 0..20 {
            let unit = |x: &[f32]| ((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() - 1.0).abs() < 1e-5;
            // The synthetic strips lie flat on a line at rest; folded by the motion, their
            // normals are unit vectors (zero only where a triangle stays degenerate).
            assert!(unit(&n[3 * v..]) || n[3 * v..3 * v + 3] == [0.0; 3], "vertex {v}: normal {:?}", &n[3 * v..3 * v + 3]);
            assert_eq!(t[4 * v + 3], render.tangents.as_ref().unwrap()[v][3], "tangent w of vertex {v}");
        }
    }
}

#[test]
fn a_portrait_without_a_render_asset_has_one_primitive_and_no_attributes() {
    let bytes = packed(&data(false));
    let p = open(&bytes).unwrap();
    // SAFETY: `p` is open; every output is a local of the right size.
    unsafe {
        let mut count = 0u32;
        assert_eq!(qv_portrait_primitive_count(p, &mut count), qv_status::QV_OK);
        assert_eq!(count, 1);
        let mut prim = qv_primitive::default();
        assert_eq!(qv_portrait_primitive(p, 0, &mut prim), qv_status::QV_OK);
        assert_eq!((prim.first_triangle, prim.triangle_count, prim.first_vertex, prim.vertex_count, prim.material), (0, 18, 0, 20, QV_NO_MATERIAL));
        let mut a = std::mem::MaybeUninit::<qv_attribute>::uninit();
        assert_eq!(qv_portrait_attribute(p, QV_ATTRIBUTE_TEXCOORD, 0, a.as_mut_ptr()), qv_status::QV_ERROR_MISSING_SECTION);
        let (mut name, mut len) = (std::ptr::null(), 0usize);
        assert_eq!(qv_portrait_material_name(p, 0, &mut name, &mut len), qv_status::QV_ERROR_MISSING_SECTION);
        let mut up = [0.0f32; 3];
        assert_eq!(qv_portrait_up_axis(p, up.as_mut_ptr(), 3), qv_status::QV_OK);
        assert_eq!(up, [0.0, 0.0, 1.0], "+Z, as before format 1.9");
    }
    assert_eq!(pack::section_table(&bytes).iter().filter(|s| ["MATL", "VNRM", "VTAN", "VTEX", "VCOL"].contains(&s.0.as_str())).count(), 0);
}

/// `bytes` with u32 words of section `tag` replaced, resealed, opened.
fn with_words(bytes: &[u8], tag: u32, words: &[(usize, u32)]) -> Result<(), qv_status> {
    let name = String::from_utf8(tag.to_le_bytes().to_vec()).unwrap();
    let (_, _, offset, _) = section_table(bytes).into_iter().find(|s| s.0 == name).unwrap();
    let mut b = bytes.to_vec();
    for &(word, value) in words {
        let at = offset as usize + 4 * word;
        b[at..at + 4].copy_from_slice(&value.to_le_bytes());
    }
    seal(&mut b);
    open(&AlignedBytes::new(&b)).map(drop)
}

fn with_word(bytes: &[u8], tag: u32, word: usize, value: u32) -> Result<(), qv_status> {
    with_words(bytes, tag, &[(word, value)])
}

#[test]
fn damaged_render_sections_are_refused() {
    let bytes = packed(&data(true));
    assert!(with_word(&bytes, materials::TAG, 0, 2).is_ok(), "the untouched word");
    let malformed = Err(qv_status::QV_ERROR_MALFORMED);
    // MATL: a primitive that starts elsewhere, a vertex range that misses one, a material
    // past the table, a reserved word.
    assert_eq!(with_word(&bytes, materials::TAG, 4 + 8, 3), malformed);
    assert_eq!(with_word(&bytes, materials::TAG, 4 + 8 + 3, 9), malformed);
    assert_eq!(with_word(&bytes, materials::TAG, 4 + 4, 2), malformed);
    assert_eq!(with_word(&bytes, materials::TAG, 4 + 5, 1), malformed);
    // A triangle of one primitive using another's vertex: the first primitive one vertex
    // shorter and the second one longer, so both still tile the vertices.
    assert!(with_words(&bytes, materials::TAG, &[(4 + 3, 10), (4 + 8 + 2, 10), (4 + 8 + 3, 10)]).is_ok(), "the same ranges");
    assert_eq!(with_words(&bytes, materials::TAG, &[(4 + 3, 9), (4 + 8 + 2, 9), (4 + 8 + 3, 11)]), malformed);
    // An attribute's set count, a normal of another length, a tangent's w.
    assert_eq!(with_word(&bytes, attributes::TEXCOORDS_TAG, 0, 9), malformed);
    assert_eq!(with_word(&bytes, attributes::NORMALS_TAG, 4, 2.0f32.to_bits()), malformed);
    assert_eq!(with_word(&bytes, attributes::TANGENTS_TAG, 4 + 3, 0.5f32.to_bits()), malformed);
    assert_eq!(with_word(&bytes, attributes::COLORS_TAG, 4, f32::NAN.to_bits()), Err(qv_status::QV_ERROR_NOT_FINITE));
    // RING: a corner past the vertices, offsets that do not ascend.
    assert_eq!(with_word(&bytes, ring::TAG, 4 + 21, 20), malformed);
    assert_eq!(with_word(&bytes, ring::TAG, 4 + 1, 1000), malformed);
    // META's up axis: a value no axis has.
    assert_eq!(with_word(&bytes, quaver::sections::meta::TAG, 11, 6), malformed);
}

#[test]
fn a_portrait_that_is_not_z_up_says_format_1_9() {
    let mut d = data(false);
    d.up = UpAxis::PosY;
    let bytes = pack::write(&d, &PackOptions::default()).unwrap();
    assert_eq!(u16::from_le_bytes([bytes[10], bytes[11]]), 9);
    d.up = UpAxis::PosZ;
    assert!(u16::from_le_bytes(pack::write(&d, &PackOptions::default()).unwrap()[10..12].try_into().unwrap()) < 9);
}

#[test]
fn a_tool_lists_the_portraits_sections_and_format_version() {
    let bytes = packed(&data(true));
    let p = open(&bytes).unwrap();
    let table = section_table(&bytes);
    // SAFETY: `p` is open; every output is a local.
    unsafe {
        let (mut major, mut minor) = (0u32, 0u32);
        assert_eq!(qv_portrait_format_version(p, &mut major, &mut minor), qv_status::QV_OK);
        assert_eq!((major, minor), (1, QV_FORMAT_MINOR));
        let mut count = 0u32;
        assert_eq!(qv_portrait_section_count(p, &mut count), qv_status::QV_OK);
        assert_eq!(count as usize, table.len());
        for (i, (name, flags, _, size)) in table.iter().enumerate() {
            let mut s = qv_section_info::default();
            assert_eq!(qv_portrait_section(p, i as u32, &mut s), qv_status::QV_OK);
            assert_eq!((std::str::from_utf8(&s.tag).unwrap(), s.required, s.read, s.size), (name.as_str(), *flags, 1, *size), "section {i}");
            assert_eq!(s.minor, quaver::sections::info(u32::from_le_bytes(s.tag)).unwrap().minor as u32);
        }
        let mut s = qv_section_info::default();
        assert_eq!(qv_portrait_section(p, count, &mut s), qv_status::QV_ERROR_OUT_OF_RANGE);
        assert_eq!(s, qv_section_info::default(), "written on failure");
    }
}
