//! The golden portraits under tests/golden/: committed once per format version and never
//! changed. Each must keep its exact bytes, keep opening with the same contents, and the
//! writer must still produce the newest golden of each set of sections from the same
//! data. A format change adds a new golden (and a line below); it never re-blesses one.

use quaver::format::header;
use quaver::sections::{
    self, attributes, bounds, hits, lookup_index, materials, mixes, names, normal_basis, ring, strengths, transfer, transport, triangles, velocities,
};
use quaver::Portrait;
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec};

/// Every golden file: (name, length, CRC-32C of all its bytes). A golden whose bytes
/// change fails here; a file in tests/golden/ missing from this list fails too.
const GOLDENS: [(&str, usize, u32); 12] = [
    ("v1.0.qvp", 46416, 0xebbe_9028),
    ("v1.1.qvp", 52784, 0x0474_c943),
    // Written when NBAS was added under minor 1, before sections carried their own
    // minor; NBAS is minor 2 since, so the writer no longer reproduces this file.
    ("v1.1-nbas.qvp", 53392, 0xc507_8cb4),
    ("v1.2.qvp", 53392, 0xa004_adb8),
    ("v1.3.qvp", 61552, 0x0ef4_6a17),
    ("v1.4.qvp", 61712, 0x71c2_6dd2),
    ("v1.5.qvp", 61920, 0xc184_3357),
    ("v1.6.qvp", 121712, 0xdc9e_02e5),
    ("v1.7.qvp", 122432, 0x4b1c_635d),
    ("v1.8.qvp", 184000, 0x1c77_cfa7),
    ("v1.9.qvp", 185312, 0x0348_e3a7),
    ("v1.10.qvp", 185536, 0xf525_72fb),
];

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden");

fn small_portrait(options: &PackOptions) -> Vec<u8> {
    small_portrait_with(options, &[])
}

/// `small_portrait` with excitation 0 also baked at `strengths` (a `STRN` family from v1.6).
fn small_portrait_with(options: &PackOptions, strengths: &'static [f64]) -> Vec<u8> {
    let spec = SyntheticSpec { vertices: 12, reduced_dim: 3, excitations: 2, irfs_per_excitation: 3, samples: 6, strengths, ..Default::default() };
    pack::write(&synthetic(&spec).0, options).expect("pack")
}

/// The extra strengths of the goldens from v1.6.
const STRENGTHS: &[f64] = &[0.5, 2.0];

/// The data of the goldens from v1.8: three excitations, excitation 0 also at the
/// strengths of v1.6 (entries 3 and 4) and mixed with excitation 2 at weight 0.5 (entry 5).
fn mixed_portrait(options: &PackOptions) -> Vec<u8> {
    mixed_portrait_with(options, false)
}

/// `mixed_portrait`'s data, and with `render` a render asset of two primitives (the
/// goldens from v1.9).
fn mixed_portrait_with(options: &PackOptions, render: bool) -> Vec<u8> {
    let spec = SyntheticSpec {
        vertices: 12,
        reduced_dim: 3,
        excitations: 3,
        irfs_per_excitation: 3,
        samples: 6,
        strengths: STRENGTHS,
        mixes: &[0.5],
        render,
        ..Default::default()
    };
    pack::write(&synthetic(&spec).0, options).expect("pack")
}

/// The render asset's sections of the goldens from v1.9.
const RENDER: [u32; 6] = [materials::TAG, attributes::NORMALS_TAG, attributes::TANGENTS_TAG, attributes::TEXCOORDS_TAG, attributes::COLORS_TAG, ring::TAG];

fn read(name: &str) -> Vec<u8> {
    std::fs::read(format!("{DIR}/{name}")).unwrap_or_else(|e| panic!("tests/golden/{name}: {e}"))
}

fn minor(bytes: &[u8]) -> u16 {
    u16::from_le_bytes([bytes[header::MINOR], bytes[header::MINOR + 1]])
}

#[test]
fn goldens_keep_their_bytes() {
    for (name, len, crc) in GOLDENS {
        let bytes = read(name);
        assert_eq!((bytes.len(), quaver::crc32c::checksum(&bytes)), (len, crc), "tests/golden/{name} changed: goldens are immutable, add a new one instead");
    }
    for entry in std::fs::read_dir(DIR).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".qvp") {
            assert!(GOLDENS.iter().any(|g| g.0 == name), "tests/golden/{name} is not listed in GOLDENS");
        }
    }
}

/// Opens every golden and checks what it holds: (name, minor, optional sections present).
#[test]
fn goldens_open_with_their_contents() {
    let v1_5: &[u32] = &[velocities::TAG, names::TAG, triangles::TAG, normal_basis::TAG, bounds::TAG, lookup_index::TAG, transport::TAG];
    let v1_6 = [v1_5, &[strengths::TAG]].concat();
    let v1_7 = [&v1_6[..], &[transfer::TAG]].concat();
    let v1_8 = [&v1_7[..], &[mixes::TAG]].concat();
    let v1_9 = [&v1_8[..], &RENDER].concat();
    let v1_10 = [&v1_9[..], &[hits::TAG]].concat();
    let expected: [(&str, u16, &[u32], u32); 12] = [
        ("v1.0.qvp", 0, &[velocities::TAG, names::TAG], 246),
        ("v1.1.qvp", 1, &[velocities::TAG, names::TAG, triangles::TAG, bounds::TAG], 246),
        ("v1.1-nbas.qvp", 1, &[velocities::TAG, names::TAG, triangles::TAG, normal_basis::TAG, bounds::TAG], 246),
        ("v1.2.qvp", 2, &[velocities::TAG, names::TAG, triangles::TAG, normal_basis::TAG, bounds::TAG], 246),
        ("v1.3.qvp", 3, &[velocities::TAG, names::TAG, triangles::TAG, normal_basis::TAG, bounds::TAG, lookup_index::TAG], 246),
        ("v1.4.qvp", 4, &[velocities::TAG, names::TAG, triangles::TAG, normal_basis::TAG, bounds::TAG, lookup_index::TAG], 246),
        ("v1.5.qvp", 5, v1_5, 246),
        ("v1.6.qvp", 6, &v1_6, 489),
        ("v1.7.qvp", 7, &v1_7, 489),
        ("v1.8.qvp", 8, &v1_8, 735),
        ("v1.9.qvp", 9, &v1_9, 735),
        ("v1.10.qvp", 10, &v1_10, 735),
    ];
    for (name, want_minor, optional, irfs) in expected {
        let bytes = AlignedBytes::new(&read(name));
        let p = Portrait::open(&bytes).unwrap_or_else(|s| panic!("{name}: {s}"));
        assert_eq!(minor(&bytes), want_minor, "{name}");
        assert_eq!((p.meta().vertex_count, p.meta().reduced_dim, p.meta().irf_count), (12, 3, irfs), "{name}");
        assert_eq!(p.find_excitation(b"push0"), Ok(1), "{name}");
        for info in sections::REGISTRY.iter().filter(|i| !i.required) {
            assert_eq!(p.section(info.tag).is_some(), optional.contains(&info.tag), "{name}: section {:?}", info.name());
        }
        if optional.contains(&strengths::TAG) {
            let level = if optional.contains(&mixes::TAG) { 4 } else { 3 };
            assert_eq!((p.strength_range(0), p.find_excitation(b"poke0@2")), (Some((0.5, 2.0)), Ok(level)), "{name}");
        }
        if optional.contains(&hits::TAG) {
            let l = p.landing(2).expect("HITS");
            assert_eq!((l.center, l.radius_m, l.direction, l.momentum_n_s), ([0.2, 0.0, 0.0], 0.25, [0.0, 0.0, 1.0], 2.0), "{name}");
        }
        if optional.contains(&mixes::TAG) {
            assert_eq!((p.mix_of(5), p.find_excitation(b"poke0+tap0@0.5")), (Some((0, 2, 0.5)), Ok(5)), "{name}");
        }
        if optional.contains(&transfer::TAG) {
            let t = p.transfer().expect("XFER");
            assert_eq!((t.channels, t.rank, t.order), (4, 2, 2), "{name}");
        }
        let render = optional.contains(&materials::TAG);
        if optional.contains(&triangles::TAG) {
            assert_eq!(p.triangles().map(|t| t.count()), Some(if render { 8 } else { 10 }), "{name}");
        }
        assert_eq!(p.meta().up, if render { quaver::sections::meta::UpAxis::PosY } else { quaver::sections::meta::UpAxis::PosZ }, "{name}");
        if render {
            let m = p.materials().expect("MATL");
            assert_eq!((m.primitive_count(), m.material_count(), m.name(0), m.name(1)), (2, 2, Some("skin"), Some("cap")), "{name}");
            assert_eq!(
                m.primitive(1).map(|x| (x.first_triangle, x.triangle_count, x.first_vertex, x.vertex_count, x.material)),
                Some((4, 4, 6, 6, 1)),
                "{name}"
            );
            assert_eq!(p.attribute(attributes::Kind::TexCoord).map(|a| a.sets), Some(2), "{name}");
            assert!(p.attribute(attributes::Kind::Tangent).is_some() && p.ring().is_some(), "{name}");
        }
    }
}

/// The writer still writes the newest golden of each set of sections, byte for byte.
#[test]
fn the_writer_reproduces_the_newest_goldens() {
    let renderer = PackOptions::default().with(triangles::TAG).with(bounds::TAG);
    let v1_2 = renderer.clone().with(normal_basis::TAG);
    let v1_3 = v1_2.clone().with(lookup_index::TAG);
    let v1_8 = v1_3.clone().with_basis(pack::BasisLayout::Blocked).with(transport::TAG).with(strengths::TAG).with(transfer::TAG).with(mixes::TAG);
    let v1_9 = RENDER.into_iter().fold(v1_8, PackOptions::with);
    for (name, options) in [
        ("v1.0.qvp", PackOptions::default()),
        ("v1.1.qvp", renderer),
        ("v1.2.qvp", v1_2),
        ("v1.3.qvp", v1_3.clone()),
        ("v1.4.qvp", v1_3.clone().with_basis(pack::BasisLayout::Blocked)),
        ("v1.5.qvp", v1_3.clone().with_basis(pack::BasisLayout::Blocked).with(transport::TAG)),
        ("v1.6.qvp", v1_3.clone().with_basis(pack::BasisLayout::Blocked).with(transport::TAG).with(strengths::TAG)),
        ("v1.7.qvp", v1_3.clone().with_basis(pack::BasisLayout::Blocked).with(transport::TAG).with(strengths::TAG).with(transfer::TAG)),
        ("v1.8.qvp", v1_3.clone().with_basis(pack::BasisLayout::Blocked).with(transport::TAG).with(strengths::TAG).with(transfer::TAG).with(mixes::TAG)),
        ("v1.9.qvp", v1_9.clone()),
        ("v1.10.qvp", v1_9.with(hits::TAG)),
    ] {
        let fresh = match name {
            "v1.6.qvp" | "v1.7.qvp" => small_portrait_with(&options, STRENGTHS),
            "v1.8.qvp" => mixed_portrait(&options),
            "v1.9.qvp" | "v1.10.qvp" => mixed_portrait_with(&options, true),
            _ => small_portrait(&options),
        };
        if std::env::var_os("QUAVER_BLESS_NEW").is_some() && !std::path::Path::new(&format!("{DIR}/{name}")).exists() {
            std::fs::write(format!("{DIR}/{name}"), &fresh).unwrap();
        }
        assert!(read(name) == fresh, "the writer's output for {name} changed: a format change adds a new golden");
    }
}
