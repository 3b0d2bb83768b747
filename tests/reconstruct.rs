//! Reconstruction in every basis layout: the blocked basis gives the vertex-major
//! basis's positions bit for bit over any range (partial blocks included), the f16 basis
//! those of its decoded values, a batch of instances what each instance gives alone, and
//! `qv_portrait_basis_layout` describes where every element lies (as a vertex shader
//! reads it); a damaged blocked basis is refused.

use quaver::ffi::{qv_basis_layout, qv_portrait_basis, qv_portrait_basis_layout, qv_portrait_open, QV_ELEMENT_F16, QV_LAYOUT_BLOCKED};
use quaver::reconstruct::{reconstruct, reconstruct_many};
use quaver::sections::basis::BLOCKED_TAG;
use quaver::{qv_status, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, seal, section_table, BasisLayout, PackOptions, PortraitData, Section};
use quaver_bake::synthetic::{synthetic, SplitMix, SyntheticSpec};

fn data() -> PortraitData {
    // 45 vertices: five full blocks and a partial one.
    synthetic(&SyntheticSpec { vertices: 45, reduced_dim: 7, ..Default::default() }).0
}

fn packed(d: &PortraitData, layout: BasisLayout) -> AlignedBytes {
    AlignedBytes::new(&pack::write(d, &PackOptions::default().with_basis(layout)).unwrap())
}

fn states(r: usize, n: usize) -> Vec<Vec<f32>> {
    let mut rng = SplitMix(4);
    (0..n).map(|_| (0..r).map(|_| rng.range(-2.0, 2.0) as f32).collect()).collect()
}

#[test]
fn blocked_and_vertex_major_bases_give_the_same_bits_over_any_range() {
    let d = data();
    let (vertex, blocked) = (packed(&d, BasisLayout::Vertex), packed(&d, BasisLayout::Blocked));
    let (a, b) = (Portrait::open(&vertex).unwrap(), Portrait::open(&blocked).unwrap());
    assert!(b.section(BLOCKED_TAG).is_some() && b.basis_rows(0, 1).is_none());
    for q in states(7, 20) {
        for (first, count) in [(0u32, 45u32), (0, 8), (3, 5), (7, 2), (8, 16), (13, 30), (40, 5), (44, 1), (10, 0)] {
            let (mut x, mut y) = (vec![0.0f32; 3 * count as usize], vec![0.0f32; 3 * count as usize]);
            reconstruct(&a, &q, first, count, &mut x).unwrap();
            reconstruct(&b, &q, first, count, &mut y).unwrap();
            assert!(x.iter().zip(&y).all(|(p, s)| p.to_bits() == s.to_bits()), "range {first}+{count}");
        }
    }
}

#[test]
fn the_f16_basis_plays_its_decoded_values_and_says_how_far_that_is() {
    let d = data();
    let half = packed(&d, BasisLayout::BlockedF16);
    let p = Portrait::open(&half).unwrap();
    // The same data with the basis rounded to f16 and stored as f32: the same bits.
    let mut rounded = d.clone();
    rounded.basis.iter_mut().for_each(|u| *u = half::f16::from_f32(*u).to_f32());
    let reference = packed(&rounded, BasisLayout::Vertex);
    let r = Portrait::open(&reference).unwrap();
    let (mut x, mut y) = (vec![0.0f32; 3 * 45], vec![0.0f32; 3 * 45]);
    for q in states(7, 10) {
        reconstruct(&p, &q, 0, 45, &mut x).unwrap();
        reconstruct(&r, &q, 0, 45, &mut y).unwrap();
        assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
    // f16 keeps 11 significant bits: each element within 2⁻¹¹ of itself.
    for v in 0..45 {
        for i in 0..7 {
            for a in 0..3 {
                let (exact, stored) = (d.basis[(v * 7 + i) * 3 + a], p.basis_value(v, i, a).unwrap());
                assert!((exact - stored).abs() <= exact.abs() * 2f32.powi(-11) + 2f32.powi(-25));
            }
        }
    }
}

#[test]
fn a_batch_of_instances_gives_each_its_own_positions() {
    let d = data();
    for layout in [BasisLayout::Vertex, BasisLayout::Blocked, BasisLayout::BlockedF16] {
        let bytes = packed(&d, layout);
        let p = Portrait::open(&bytes).unwrap();
        let qs = states(7, 9);
        let views: Vec<&[f32]> = qs.iter().map(|q| q.as_slice()).collect();
        let (first, count, stride) = (5u32, 33u32, 3 * 33 + 7);
        let mut batch = batch_against_alone(&p, &qs, first, count, stride, &format!("{layout:?}"));
        // The gap between instances is left alone.
        for k in 0..8 {
            assert!(batch[k * stride + 3 * count as usize..(k + 1) * stride].iter().all(|x| x.is_nan()));
        }
        // Arguments: a stride shorter than one instance, an output too short.
        assert_eq!(reconstruct_many(&p, &views, 0, 10, &mut batch, 29), Err(Status::QV_ERROR_OUT_OF_RANGE));
        assert_eq!(reconstruct_many(&p, &views, 0, 45, &mut batch[..100], 135), Err(Status::QV_ERROR_BUFFER_TOO_SMALL));
    }
}

/// One batch of `qs` over [first, first + count) at `stride` (NaN between instances),
/// each instance's positions asserted to be its own call's bits; the batch's output.
fn batch_against_alone(p: &Portrait<'_>, qs: &[Vec<f32>], first: u32, count: u32, stride: usize, what: &str) -> Vec<f32> {
    let views: Vec<&[f32]> = qs.iter().map(|q| q.as_slice()).collect();
    let mut batch = vec![f32::NAN; stride * qs.len()];
    reconstruct_many(p, &views, first, count, &mut batch, stride).unwrap();
    for (k, q) in qs.iter().enumerate() {
        let mut alone = vec![0.0f32; 3 * count as usize];
        reconstruct(p, q, first, count, &mut alone).unwrap();
        let got = &batch[k * stride..k * stride + 3 * count as usize];
        assert!(got.iter().zip(&alone).all(|(a, b)| a.to_bits() == b.to_bits()), "{what}, instance {k}");
    }
    batch
}

/// A batch over many blocks runs each state over a chunk of blocks at a time (the basis
/// of a chunk stays in cache): ranges that start inside a block, end inside one and span
/// several chunks still give each instance its own call's bits.
#[test]
fn a_batch_over_many_blocks_gives_each_its_own_positions() {
    let d = synthetic(&SyntheticSpec { vertices: 1_003, reduced_dim: 7, ..Default::default() }).0;
    for layout in [BasisLayout::Blocked, BasisLayout::BlockedF16] {
        let bytes = packed(&d, layout);
        let p = Portrait::open(&bytes).unwrap();
        let qs = states(7, 5);
        for (first, count) in [(0u32, 1_003u32), (3, 997), (9, 700), (200, 8)] {
            batch_against_alone(&p, &qs, first, count, 3 * count as usize + 1, &format!("{layout:?}, range {first}+{count}"));
        }
    }
}

/// Element (v, i, a) of U read through the strides `qv_portrait_basis_layout` gives, as
/// a vertex shader would read the uploaded bytes.
fn element(layout: &qv_basis_layout, v: u32, i: u32, a: u32) -> f32 {
    let at = (v / layout.block) * layout.block_stride + i * layout.mode_stride + a * layout.axis_stride + (v % layout.block) * layout.lane_stride;
    // SAFETY: the layout points into the open portrait; `at` is inside its basis.
    unsafe {
        let p = layout.basis.cast::<u8>().add(at as usize);
        if layout.element_type == QV_ELEMENT_F16 {
            half::f16::from_bits(p.cast::<u16>().read_unaligned()).to_f32()
        } else {
            p.cast::<f32>().read_unaligned()
        }
    }
}

#[test]
fn the_described_layout_reconstructs_what_the_player_does() {
    let d = data();
    for layout in [BasisLayout::Vertex, BasisLayout::Blocked, BasisLayout::BlockedF16] {
        let bytes = packed(&d, layout);
        let mut handle = std::ptr::null();
        let mut described = std::mem::MaybeUninit::<qv_basis_layout>::uninit();
        // SAFETY: the bytes are alive for the whole test; outputs are valid pointers.
        let described = unsafe {
            assert_eq!(qv_portrait_open(bytes.as_ptr().cast(), bytes.len(), &mut handle), qv_status::QV_OK);
            assert_eq!(qv_portrait_basis_layout(handle, described.as_mut_ptr()), qv_status::QV_OK);
            let mut old = std::mem::MaybeUninit::uninit();
            let expected = if layout == BasisLayout::Vertex { qv_status::QV_OK } else { qv_status::QV_ERROR_UNSUPPORTED_LAYOUT };
            assert_eq!(qv_portrait_basis(handle, old.as_mut_ptr()), expected);
            described.assume_init()
        };
        assert_eq!(described.layout == QV_LAYOUT_BLOCKED, layout != BasisLayout::Vertex);
        let p = Portrait::open(&bytes).unwrap();
        let q = &states(7, 1)[0];
        let mut player = vec![0.0f32; 3 * 45];
        reconstruct(&p, q, 0, 45, &mut player).unwrap();
        for v in 0..45u32 {
            for a in 0..3u32 {
                // The shader's sum, in the player's order.
                let mut s = p.rest_positions()[(3 * v + a) as usize];
                for i in 0..7u32 {
                    s += element(&described, v, i, a) * q[i as usize];
                }
                assert_eq!(s.to_bits(), player[(3 * v + a) as usize].to_bits(), "{layout:?}: vertex {v} axis {a}");
            }
        }
    }
}

#[test]
fn a_damaged_blocked_basis_is_refused() {
    let d = data();
    let bytes = packed(&d, BasisLayout::Blocked).to_vec();
    let (_, _, offset, size) = section_table(&bytes).into_iter().find(|s| s.0 == "BBLK").unwrap();
    let edit = |at: usize, word: u32| {
        let mut b = bytes.clone();
        b[offset as usize + at..offset as usize + at + 4].copy_from_slice(&word.to_le_bytes());
        seal(&mut b);
        Portrait::open(&AlignedBytes::new(&b)).map(|_| ())
    };
    let malformed = Err(Status::QV_ERROR_MALFORMED);
    assert_eq!(edit(0, 4), malformed, "block size");
    assert_eq!(edit(4, 2), malformed, "element type");
    assert_eq!(edit(8, 1), malformed, "reserved");
    // A padding lane of the last block (vertex 45 of 48) that is not zero.
    let padding = 16 + 4 * ((5 * 7 * 3) * 8 + 5);
    assert_eq!(edit(padding, 1.0f32.to_bits()), malformed, "padding");
    assert_eq!(edit(16, f32::NAN.to_bits()), Err(Status::QV_ERROR_NOT_FINITE));
    assert!(size as usize > padding);
    // Both bases at once.
    let vertex = packed(&d, BasisLayout::Vertex);
    let sections = |b: &[u8]| -> Vec<Section> {
        section_table(b)
            .into_iter()
            .map(|(tag, flags, offset, size)| Section {
                tag: u32::from_le_bytes(tag.as_bytes().try_into().unwrap()),
                flags,
                bytes: b[offset as usize..(offset + size) as usize].to_vec(),
            })
            .collect()
    };
    let mut both = sections(&vertex);
    both.insert(3, sections(&bytes).into_iter().find(|s| s.tag == BLOCKED_TAG).unwrap());
    assert_eq!(Portrait::open(&AlignedBytes::new(&pack::assemble(&both))).map(|_| ()), malformed);
}
