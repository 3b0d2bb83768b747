//! Excite cost with the lookup index against the scan, side by side on the same library
//! (walks of the analytic oscillators, shaped like a bake's), at 64 to 65,536 IRFs and
//! r = 8, 32, 64. Three kinds of query:
//! - real-shaped: `qv_player_excite` during random play (the state lies along an IRF,
//!   plus the decaying mismatch), timed one call at a time;
//! - uniform: `lookup::nearest_in` at random states over the library's range;
//! - at rest: `qv_player_excite` on a body at rest, where every walk's first hit starts.
//!
//! Prints p50 / p99 / mean per call (the bars are on percentiles, which criterion does
//! not report), then criterion's own estimate of the mean excite.
//! `cargo bench -p quaver --bench lookup`; `QUAVER_LOOKUP_IRFS=64,1024` and
//! `QUAVER_LOOKUP_R=32` choose the sizes.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion};
use quaver::lookup;
use quaver::sections::lookup_index::TAG as LKIX;
use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, Choice, PackOptions};
use quaver_bake::synthetic::{walk_library, SplitMix, WalkLibrarySpec};

fn library(irfs: usize, r: usize, choice: Choice) -> AlignedBytes {
    let spec = WalkLibrarySpec { irfs, reduced_dim: r, ..Default::default() };
    AlignedBytes::new(&pack::write(&walk_library(&spec).0, &PackOptions::default().choose(LKIX, choice)).unwrap())
}

fn percentiles(mut ns: Vec<f64>) -> (f64, f64, f64) {
    ns.sort_by(f64::total_cmp);
    let at = |p: f64| ns[((ns.len() - 1) as f64 * p).round() as usize];
    (at(0.5), at(0.99), ns.iter().sum::<f64>() / ns.len() as f64)
}

/// Per-call times of `excite` during random play: a hit every few frames, 1/60 s frames.
fn excite_times(bytes: &[u8], calls: usize, seed: u64) -> Vec<f64> {
    excite_times_of(bytes, 0, calls, seed)
}

/// `excite_times` for excitation `excitation` (every other hit a random one).
fn excite_times_of(bytes: &[u8], excitation: u32, calls: usize, seed: u64) -> Vec<f64> {
    let p = Portrait::open(bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    let mut rng = SplitMix(seed);
    let mut times = Vec::with_capacity(calls);
    for n in 0.. {
        if times.len() == calls {
            break;
        }
        for _ in 0..1 + rng.next_u64() % 8 {
            player.advance(1.0 / 60.0).unwrap();
        }
        let e = if n % 2 == 0 { excitation } else { (rng.next_u64() % p.meta().excitation_count as u64) as u32 };
        let t = Instant::now();
        player.excite(black_box(e)).unwrap();
        if e == excitation {
            times.push(t.elapsed().as_nanos() as f64);
        }
    }
    times
}

/// Per-call times of `excite` on a body at rest (a player just reset): the start every
/// walk's first hit shares, so the library holds many exact ties there.
fn rest_times(bytes: &[u8], calls: usize, _seed: u64) -> Vec<f64> {
    rest_times_of(bytes, 0, calls)
}

/// `rest_times` for excitation `excitation`.
fn rest_times_of(bytes: &[u8], excitation: u32, calls: usize) -> Vec<f64> {
    let p = Portrait::open(bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    (0..calls)
        .map(|_| {
            player.reset().unwrap();
            let t = Instant::now();
            player.excite(black_box(excitation)).unwrap();
            t.elapsed().as_nanos() as f64
        })
        .collect()
}

/// Per-call times of a lookup at uniform random states.
fn uniform_times(bytes: &[u8], calls: usize, seed: u64) -> Vec<f64> {
    let p = Portrait::open(bytes).unwrap();
    let r = p.reduced_dim();
    let mut rng = SplitMix(seed);
    (0..calls)
        .map(|_| {
            let x: Vec<f32> = (0..2 * r).map(|k| (rng.range(-1.0, 1.0) / (1 + k % r) as f64) as f32).collect();
            let t = Instant::now();
            black_box(lookup::nearest_in(&p, 0, black_box(&x)));
            t.elapsed().as_nanos() as f64
        })
        .collect()
}

/// The real baked library (benches/scenes/lookup_library.toml), baked once into
/// target/bench-lookup (later runs resume from its checkpoints): excite during random
/// play with its index and with the same portrait without it.
fn baked_library() {
    let text = include_str!("scenes/lookup_library.toml");
    let scene = quaver_bake::scene::Scene::parse(text, std::path::Path::new("lookup_library.toml")).unwrap();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-lookup");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("library.qvp");
    let t = Instant::now();
    let report = quaver_bake::bake::bake(&scene, std::path::Path::new("."), &out, quaver_bake::bake::BakeOptions { shard: None, quiet: true }).unwrap();
    let index = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let scan = AlignedBytes::new(&pack::without_section(&index, LKIX));
    let p = Portrait::open(&index).unwrap();
    let sizes: Vec<String> = (0..p.meta().excitation_count + p.meta().force_count).map(|e| p.entry_irfs(e).unwrap().1.to_string()).collect();
    println!(
        "\nbaked library ({}; {} IRFs, r = {}, entries of {} IRFs; baked or resumed in {:.0} s):",
        report.simulator,
        p.meta().irf_count,
        p.reduced_dim(),
        sizes.join(" / "),
        t.elapsed().as_secs_f64()
    );
    println!("| excitation | scan p50 | scan p99 | index p50 | index p99 | at rest: scan p50 | index p50 |\n| --- | --- | --- | --- | --- | --- | --- |");
    for e in 0..p.meta().excitation_count {
        let (s50, s99, _) = percentiles(excite_times_of(&scan, e, 3_000, 5));
        let (i50, i99, _) = percentiles(excite_times_of(&index, e, 3_000, 5));
        let (rs, ri) = (percentiles(rest_times_of(&scan, e, 1_000)).0, percentiles(rest_times_of(&index, e, 1_000)).0);
        println!(
            "| {} | {:.2} µs | {:.2} µs | {:.2} µs | {:.2} µs | {:.2} µs | {:.2} µs |",
            p.name(e).unwrap_or("?"),
            s50 / 1e3,
            s99 / 1e3,
            i50 / 1e3,
            i99 / 1e3,
            rs / 1e3,
            ri / 1e3
        );
    }
}

fn main() {
    if std::env::var_os("QUAVER_LOOKUP_SKIP_BAKED").is_none() {
        baked_library();
    }
    let list = |name: &str, default: &[usize]| -> Vec<usize> {
        std::env::var(name).map_or(default.to_vec(), |v| v.split(',').filter_map(|s| s.trim().parse().ok()).collect())
    };
    let sizes = list("QUAVER_LOOKUP_IRFS", &[64, 1_024, 16_384, 65_536]);
    let dims = list("QUAVER_LOOKUP_R", &[8, 32, 64]);
    let mut criterion =
        Criterion::default().warm_up_time(Duration::from_millis(200)).measurement_time(Duration::from_secs(1)).sample_size(10).configure_from_args();
    println!("| IRFs | r | query | scan p50 | scan p99 | index p50 | index p99 | index mean | portrait MB | index share |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for &r in &dims {
        for &irfs in &sizes {
            let scan = library(irfs, r, Choice::Off);
            let index = library(irfs, r, Choice::On);
            let index_bytes = pack::section_table(&index).iter().find(|s| s.0 == "LKIX").map_or(0, |s| s.3);
            let calls = if irfs * r > 500_000 { 300 } else { 3_000 };
            for (kind, times) in [("real-shaped", excite_times as fn(&[u8], usize, u64) -> Vec<f64>), ("uniform", uniform_times), ("at rest", rest_times)] {
                let (s50, s99, _) = percentiles(times(&scan, calls, 11));
                let (i50, i99, imean) = percentiles(times(&index, 10 * calls, 11));
                println!(
                    "| {irfs} | {r} | {kind} | {:.2} µs | {:.2} µs | {:.2} µs | {:.2} µs | {:.2} µs | {:.1} | {:.1} % |",
                    s50 / 1e3,
                    s99 / 1e3,
                    i50 / 1e3,
                    i99 / 1e3,
                    imean / 1e3,
                    index.len() as f64 / 1e6,
                    100.0 * index_bytes as f64 / scan.len() as f64
                );
            }
            let mut group = criterion.benchmark_group(format!("excite_r{r}"));
            for (label, bytes) in [("scan", &scan), ("index", &index)] {
                let p = Portrait::open(bytes).unwrap();
                let mut buffer = vec![0.0; Player::buffer_len(&p)];
                let mut player = Player::new(p, &mut buffer).unwrap();
                group.bench_with_input(BenchmarkId::new(label, irfs), &irfs, |b, _| {
                    b.iter(|| {
                        player.excite(black_box(0)).unwrap();
                        player.advance(1.0 / 60.0).unwrap();
                    })
                });
            }
            group.finish();
        }
    }
    criterion.final_summary();
}
