//! Reconstruction p = p_rest + U q against the limit of reading the same bytes, in one
//! run: for each basis layout (vertex-major f32, blocked f32, blocked f16), r = 8 and 32,
//! and 1k to 1M vertices, the player's `positions`, a plain scalar loop over a
//! vertex-major basis (what an engine would write by hand), a vector read of the
//! basis's bytes (32 running sums: the read limit), and that read plus a copy of p_rest
//! into the output (the call's whole memory traffic). Then instances: K players of one
//! portrait through one batched call against K single calls, next to a plain write of
//! the K outputs (what no batch can go below). Last, radiance transfer
//! (`XFER`) next to positions on the same mesh: AO alone and every channel, with the
//! transfer rank equal to r. And triangle normals from a frame's positions next to those
//! positions, on square grids.
//!
//! `cargo bench -p quaver --bench reconstruct`; `QUAVER_RECON_VERTICES=1000,100000` and
//! `QUAVER_RECON_R=8` choose the sizes. Prints tables (GB/s of basis bytes); no
//! criterion here, since the figures that matter are ratios taken in the same process.

use std::hint::black_box;
use std::time::Instant;

use quaver::reconstruct::reconstruct_many;
use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, BasisLayout, Entry, ExcitationData, ForceData, IrfData, PackOptions, PortraitData};
use quaver_bake::synthetic::{grid_triangles, SplitMix};

fn data(r: usize, vertices: usize) -> PortraitData {
    let mut rng = SplitMix(9);
    let mut random = |n: usize| -> Vec<f32> { (0..n).map(|k| (rng.range(-1.0, 1.0) / (1 + k % r) as f64) as f32).collect() };
    let irf = |entry| IrfData { entry, start: vec![0.0; 2 * r], q: (0..4 * r).map(|k| 0.1 * (k % 7) as f32).collect(), qdot: vec![0.0; 4 * r] };
    PortraitData {
        reduced_dim: r,
        rest_positions: random(3 * vertices),
        basis: random(3 * vertices * r),
        sample_dt_s: 1.0 / 60.0,
        tau_c_s: 0.1,
        lambda_per_s: 8.0,
        rest_tolerance: 1e-3,
        forces: vec![ForceData { rest_q: vec![0.0; r], transport: Vec::new() }],
        excitations: vec![ExcitationData { name: "hit".into(), force: 0, duration_s: 0.05, strength: None, mix: None }],
        irfs: vec![irf(Entry::Excitation(0)), irf(Entry::Continuation(0))],
        triangles: Vec::new(),
        transfer: None,
        up: quaver::sections::meta::UpAxis::PosZ,
        render: None,
        hits: None,
    }
}

/// Seconds per call of `f`, the best of several batches (the machine is shared).
fn time(mut f: impl FnMut()) -> f64 {
    let mut calls = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        if t.elapsed().as_secs_f64() > 0.02 {
            break;
        }
        calls *= 2;
    }
    (0..7)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                f();
            }
            t.elapsed().as_secs_f64() / calls as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// Reads every float of `values` with 32 independent sums (four 8-lane vectors, so no
/// add waits on the one before): the vector read limit.
fn read_sum(values: &[f32]) -> f32 {
    let mut acc = [0.0f32; 32];
    for chunk in values.chunks_exact(32) {
        for lane in 0..32 {
            acc[lane] += chunk[lane];
        }
    }
    acc.iter().sum()
}

/// The same for f16 bits (the bytes a half basis reads).
fn read_sum_u16(values: &[u16]) -> u32 {
    let mut acc = [0u32; 64];
    for chunk in values.chunks_exact(64) {
        for lane in 0..64 {
            acc[lane] = acc[lane].wrapping_add(chunk[lane] as u32);
        }
    }
    acc.iter().fold(0, |a, &b| a.wrapping_add(b))
}

/// The loop an engine programmer writes: vertex-major, scalar over modes.
fn plain_loop(rest: &[f32], basis: &[f32], q: &[f32], out: &mut [f32]) {
    let r = q.len();
    for v in 0..rest.len() / 3 {
        for a in 0..3 {
            let mut s = rest[3 * v + a];
            for i in 0..r {
                s += basis[(v * r + i) * 3 + a] * q[i];
            }
            out[3 * v + a] = s;
        }
    }
}

fn list(name: &str, default: &[usize]) -> Vec<usize> {
    std::env::var(name).map_or(default.to_vec(), |v| v.split(',').filter_map(|s| s.trim().parse().ok()).collect())
}

fn main() {
    let vertex_counts = list("QUAVER_RECON_VERTICES", &[1_000, 10_000, 100_000, 1_000_000]);
    let dims = list("QUAVER_RECON_R", &[8, 32]);
    println!(
        "| layout | vertices | r | basis MB | player GB/s | plain loop GB/s | read limit GB/s | player / limit | player / (read + rest copied to output) |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for &r in &dims {
        for &vertices in &vertex_counts {
            let d = data(r, vertices);
            let q: Vec<f32> = (0..r).map(|i| 0.3 / (1 + i) as f32).collect();
            let mut out = vec![0.0f32; 3 * vertices];
            for layout in [BasisLayout::Vertex, BasisLayout::Blocked, BasisLayout::BlockedF16] {
                let bytes = AlignedBytes::new(&pack::write(&d, &PackOptions::default().with_basis(layout)).unwrap());
                let p = Portrait::open(&bytes).unwrap();
                let basis_bytes = match p.basis() {
                    quaver::sections::basis::Basis::Vertex(v) => v.len() * 4,
                    quaver::sections::basis::Basis::Blocked(quaver::sections::basis::Blocks::F32(v)) => v.len() * 4,
                    quaver::sections::basis::Basis::Blocked(quaver::sections::basis::Blocks::F16(v)) => v.len() * 2,
                };
                let player = time(|| reconstruct_many(&p, &[&q], 0, vertices as u32, black_box(&mut out), 3 * vertices).unwrap());
                let limit = match p.basis() {
                    quaver::sections::basis::Basis::Vertex(v) | quaver::sections::basis::Basis::Blocked(quaver::sections::basis::Blocks::F32(v)) => {
                        time(|| {
                            black_box(read_sum(black_box(v)));
                        })
                    }
                    quaver::sections::basis::Basis::Blocked(quaver::sections::basis::Blocks::F16(v)) => time(|| {
                        black_box(read_sum_u16(black_box(v)));
                    }),
                };
                // The whole call's traffic: that read, plus p_rest read and the output
                // written (a copy of one into the other).
                let traffic = limit + time(|| black_box(&mut out).copy_from_slice(black_box(&d.rest_positions)));
                let plain = time(|| plain_loop(&d.rest_positions, black_box(&d.basis), &q, black_box(&mut out)));
                let gbs = |s: f64| basis_bytes as f64 / s / 1e9;
                println!(
                    "| {layout:?} | {vertices} | {r} | {:.2} | {:.1} | {:.1} (f32 bytes) | {:.1} | {:.2} | {:.2} |",
                    basis_bytes as f64 / 1e6,
                    gbs(player),
                    (vertices * r * 12) as f64 / plain / 1e9,
                    gbs(limit),
                    limit / player,
                    traffic / player
                );
            }
        }
    }
    // Instances: K players of one portrait, one batched call against K single calls.
    println!("\n| layout | vertices | r | K | K single calls | one batched call | speed-up | writing the K outputs | speed-up at that floor |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let (vertices, r) = (10_000usize, 8usize);
    let d = data(r, vertices);
    for layout in [BasisLayout::Vertex, BasisLayout::Blocked] {
        let bytes = AlignedBytes::new(&pack::write(&d, &PackOptions::default().with_basis(layout)).unwrap());
        let p = Portrait::open(&bytes).unwrap();
        for k in [1usize, 8, 64] {
            let mut buffers: Vec<Vec<f32>> = (0..k).map(|_| vec![0.0; Player::buffer_len(&p)]).collect();
            let mut players: Vec<Player<'_, '_>> = buffers.iter_mut().map(|b| Player::new(p, b).unwrap()).collect();
            for (n, player) in players.iter_mut().enumerate() {
                player.excite(0).unwrap();
                player.advance(0.001 * n as f32).unwrap();
            }
            let mut out = vec![0.0f32; 3 * vertices * k];
            let single = time(|| {
                for (n, player) in players.iter().enumerate() {
                    player.positions(0, vertices as u32, black_box(&mut out[3 * vertices * n..3 * vertices * (n + 1)])).unwrap();
                }
            });
            let states: Vec<&[f32]> = players.iter().map(|p| p.reduced_state()).collect();
            let batched = time(|| reconstruct_many(&p, &states, 0, vertices as u32, black_box(&mut out), 3 * vertices).unwrap());
            // The floor of any batch: writing the K outputs once.
            let write = time(|| black_box(&mut out).fill(black_box(1.0)));
            println!(
                "| {layout:?} | {vertices} | {r} | {k} | {:.0} µs | {:.0} µs | {:.1}x | {:.0} µs | {:.1}x |",
                single * 1e6,
                batched * 1e6,
                single / batched,
                write * 1e6,
                single / write
            );
        }
    }
    // Radiance transfer next to positions, same mesh.
    println!("\n| vertices | r | r_t | map | positions µs | AO µs | AO / positions | AO + bent normal µs | all / positions | of which c(q) µs |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    // The 10k rows: the bar (r_t = r); the last: the demo's shape.
    for (vertices, r, rank, order) in [(10_000usize, 8usize, 8usize, 2usize), (10_000, 16, 16, 2), (10_000, 32, 32, 1), (426, 11, 24, 2)] {
        let mut d = data(r, vertices);
        let mut rng = SplitMix(5);
        let features = quaver_bake::transfer::feature_count(r, order);
        d.transfer = Some(quaver_bake::transfer::TransferData {
            channels: 4,
            rank,
            order,
            q0: vec![0.0; r],
            rest: (0..4 * vertices).map(|_| rng.range(0.0, 1.0) as f32).collect(),
            basis: (0..4 * rank * vertices).map(|_| rng.range(-0.1, 0.1) as f32).collect(),
            map: (0..rank * features).map(|_| rng.range(-0.1, 0.1) as f32).collect(),
        });
        let options = PackOptions::default().with_basis(BasisLayout::Blocked).with(quaver::sections::transfer::TAG);
        let bytes = AlignedBytes::new(&pack::write(&d, &options).unwrap());
        let mut buffer = Vec::new();
        let player = playing(&bytes, &mut buffer);
        let mut out = vec![0.0f32; 4 * vertices];
        let n = vertices as u32;
        let positions = time(|| player.positions(0, n, black_box(&mut out)).unwrap());
        let ao = time(|| player.transfer(0, n, quaver::transfer::Channels::AmbientOcclusion, black_box(&mut out)).unwrap());
        let all = time(|| player.transfer(0, n, quaver::transfer::Channels::All, black_box(&mut out)).unwrap());
        let coordinates = time(|| player.transfer_coordinates(black_box(&mut out)).unwrap());
        println!(
            "| {vertices} | {r} | {rank} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            if order == 2 { "quadratic" } else { "linear" },
            positions * 1e6,
            ao * 1e6,
            ao / positions,
            all * 1e6,
            all / positions,
            coordinates * 1e6
        );
    }
    // Triangle normals from this frame's positions, next to the positions, on grids.
    println!("\n| vertices | triangles | r | positions µs | normals from positions µs | normals / positions |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for vertices in [10_000usize, 100_489] {
        let r = 8;
        let mut d = data(r, vertices);
        d.triangles = grid_triangles(vertices);
        let options = PackOptions::default().with_basis(BasisLayout::Blocked).with(quaver::sections::triangles::TAG);
        let bytes = AlignedBytes::new(&pack::write(&d, &options).unwrap());
        let mut buffer = Vec::new();
        let player = playing(&bytes, &mut buffer);
        let (mut xyz, mut normals) = (vec![0.0f32; 3 * vertices], vec![0.0f32; 3 * vertices]);
        let n = vertices as u32;
        let positions = time(|| player.positions(0, n, black_box(&mut xyz)).unwrap());
        let shading = time(|| player.normals(Some(&xyz), 0, n, black_box(&mut normals)).unwrap());
        println!("| {vertices} | {} | {r} | {:.1} | {:.1} | {:.2} |", d.triangles.len(), positions * 1e6, shading * 1e6, shading / positions);
    }
}

/// A player of `bytes` 0.02 s into its first excitation, in `buffer`.
fn playing<'p, 'b>(bytes: &'p AlignedBytes, buffer: &'b mut Vec<f32>) -> Player<'p, 'b> {
    let p = Portrait::open(bytes).unwrap();
    buffer.resize(Player::buffer_len(&p), 0.0);
    let mut player = Player::new(p, buffer).unwrap();
    player.excite(0).unwrap();
    player.advance(0.02).unwrap();
    player
}
