//! Run-time costs of the player: `advance`, `excite` (the nearest-start lookup) across
//! library sizes and reduced dimensions, `excite_scaled` and `excite_mix` next to `excite`, and `positions` next to a plain copy of the same
//! number of basis bytes, in the same run.
//!
//!     cargo bench -p quaver --bench player

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use quaver::sections::{bounds, normal_basis, triangles};
use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, BasisLayout, Entry, ExcitationData, ForceData, IrfData, PackOptions, PortraitData};
use quaver_bake::synthetic::{grid_triangles, synthetic, SplitMix, SyntheticSpec};

/// One excitation with `irfs` random start states at dimension `r`, `vertices` vertices.
/// Coordinate i has spread 1/(1 + i), as PCA coordinates' variances decay.
fn portrait(irfs: usize, r: usize, vertices: usize) -> AlignedBytes {
    portrait_with(irfs, r, vertices, PackOptions::default().with_basis(BasisLayout::Blocked).with(triangles::TAG).with(bounds::TAG))
}

fn portrait_with(irfs: usize, r: usize, vertices: usize, options: PackOptions) -> AlignedBytes {
    let mut rng = SplitMix(9);
    let mut random = |n: usize| -> Vec<f32> { (0..n).map(|k| (rng.range(-1.0, 1.0) / (1 + k % r) as f64) as f32).collect() };
    let mut list: Vec<IrfData> =
        (0..irfs).map(|_| IrfData { entry: Entry::Excitation(0), start: random(2 * r), q: random(4 * r), qdot: random(4 * r) }).collect();
    list.push(IrfData { entry: Entry::Continuation(0), start: random(2 * r), q: random(4 * r), qdot: random(4 * r) });
    let data = PortraitData {
        reduced_dim: r,
        rest_positions: random(3 * vertices),
        basis: random(3 * vertices * r),
        sample_dt_s: 1.0 / 60.0,
        tau_c_s: 0.1,
        lambda_per_s: 8.0,
        rest_tolerance: 1e-3,
        forces: vec![ForceData { rest_q: vec![0.0; r], transport: Vec::new() }],
        excitations: vec![ExcitationData { name: "hit".into(), force: 0, duration_s: 0.05, strength: None, mix: None }],
        irfs: list,
        triangles: grid_triangles(vertices),
        transfer: None,
        up: quaver::sections::meta::UpAxis::PosZ,
        render: None,
        hits: None,
    };
    AlignedBytes::new(&pack::write(&data, &options).unwrap())
}

fn configure(c: &mut Criterion) -> Criterion {
    std::mem::take(c).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1)).sample_size(20)
}

fn advance(c: &mut Criterion) {
    let bytes = AlignedBytes::new(&pack::write(&synthetic(&SyntheticSpec::default()).0, &PackOptions::default()).unwrap());
    let p = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    let mut frame = 0u32;
    c.bench_function("advance/r6_cubic_dt1_60", |b| {
        b.iter(|| {
            frame = frame.wrapping_add(1);
            if frame % 30 == 0 {
                player.excite(frame / 30 % 3).unwrap();
            }
            player.advance(black_box(1.0 / 60.0)).unwrap();
        })
    });
}

fn excite(c: &mut Criterion) {
    let mut group = c.benchmark_group("excite");
    for r in [8usize, 32, 64] {
        for irfs in [64usize, 1024, 16384] {
            let bytes = portrait(irfs, r, 8);
            let p = Portrait::open(&bytes).unwrap();
            let mut buffer = vec![0.0; Player::buffer_len(&p)];
            let mut player = Player::new(p, &mut buffer).unwrap();
            group.bench_with_input(BenchmarkId::new(format!("r{r}"), irfs), &irfs, |b, _| {
                b.iter(|| {
                    player.excite(black_box(0)).unwrap();
                    player.advance(0.01).unwrap(); // move the state so lookups differ
                })
            });
        }
    }
    group.finish();
}

/// `excite_scaled` next to `excite` on one portrait (the synthetic one, r = 6, its
/// excitation 0 also baked at 0.5 and 2): at a baked strength (one lookup, after the
/// family scan) and between two (two lookups, then two IRFs interpolated per advance).
/// And `excite_mix` of excitations 0 and 2 (a `MIXW` level at 0.5 between them): at
/// the level, and between an end and the level.
fn excite_scaled(c: &mut Criterion) {
    let spec = SyntheticSpec { strengths: &[0.5, 2.0], mixes: &[0.5], ..Default::default() };
    let options = PackOptions::default().with(quaver::sections::strengths::TAG).with(quaver::sections::mixes::TAG);
    let bytes = AlignedBytes::new(&pack::write(&synthetic(&spec).0, &options).unwrap());
    let p = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    let mut group = c.benchmark_group("excite_scaled_r6");
    enum Hit {
        Plain,
        Scaled(f32),
        Mix(f32),
    }
    let hits = [
        ("excite", Hit::Plain),
        ("at_a_baked_strength", Hit::Scaled(1.0)),
        ("between_two", Hit::Scaled(1.37)),
        ("mix_at_a_baked_weight", Hit::Mix(0.5)),
        ("mix_between_two", Hit::Mix(0.3)),
    ];
    for (label, hit) in hits {
        group.bench_function(label, |b| {
            b.iter(|| {
                match hit {
                    Hit::Plain => player.excite(black_box(0)).unwrap(),
                    Hit::Scaled(s) => player.excite_scaled(black_box(0), black_box(s)).unwrap(),
                    Hit::Mix(w) => player.excite_mix(black_box(0), black_box(2), black_box(w)).unwrap(),
                }
                player.advance(0.01).unwrap();
            })
        });
    }
    group.finish();
}

/// What a renderer adds per frame, next to positions of the same mesh (r = 8, a grid
/// of 10,000 vertices): normals from this frame's positions, normals reconstructing
/// their own corners, and bounds.
fn shading(c: &mut Criterion) {
    let (r, vertices) = (8, 10_000usize);
    let bytes = portrait(1, r, vertices);
    let p = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    player.excite(0).unwrap();
    player.advance(0.01).unwrap();
    let mut xyz = vec![0.0f32; 3 * vertices];
    let mut normals = vec![0.0f32; 3 * vertices];
    player.positions(0, vertices as u32, &mut xyz).unwrap();
    let mut group = c.benchmark_group("shading_r8_10k");
    group.bench_function("positions", |b| b.iter(|| player.positions(0, vertices as u32, black_box(&mut xyz)).unwrap()));
    group.bench_function("normals_from_positions", |b| b.iter(|| player.normals(Some(&xyz), 0, vertices as u32, black_box(&mut normals)).unwrap()));
    group.bench_function("normals_reconstructing", |b| b.iter(|| player.normals(None, 0, vertices as u32, black_box(&mut normals)).unwrap()));
    group.bench_function("bounds", |b| b.iter(|| black_box(player.bounds().unwrap())));
    // The same mesh with a normal basis instead of triangles.
    let bytes = portrait_with(1, r, vertices, PackOptions::default().with(normal_basis::TAG).with(bounds::TAG));
    let p = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&p)];
    let mut basis_player = Player::new(p, &mut buffer).unwrap();
    basis_player.excite(0).unwrap();
    basis_player.advance(0.01).unwrap();
    group.bench_function("normals_from_basis", |b| b.iter(|| basis_player.normals(None, 0, vertices as u32, black_box(&mut normals)).unwrap()));
    group.finish();
}

criterion_group! { name = benches; config = configure(&mut Criterion::default()); targets = advance, excite, excite_scaled, shading }
criterion_main!(benches);
