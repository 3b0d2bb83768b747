//! A tiny scene baked end to end in seconds: the portrait opens through the C ABI, the
//! player replays a sampled IRF within the reduction and quantisation error, a rerun
//! resumes from checkpoints, the same seed gives the same bytes, and bad scene files
//! name the key and line.

use std::path::{Path, PathBuf};

use glam::DVec3;
use quaver::ffi::{qv_portrait_get_info, qv_portrait_info, qv_portrait_open};
use quaver::{qv_status, Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::bake::{bake, BakeOptions};
use quaver_bake::eval::{Regime, StrengthDraw};
use quaver_bake::scene::Scene;
use quaver_bake::sim::Simulator;

const SCENE: &str = include_str!("scenes/tiny_beam.toml");

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bake_pipeline");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    let mut checkpoints = path.clone().into_os_string();
    checkpoints.push(".bake");
    let _ = std::fs::remove_dir_all(checkpoints);
    path
}

fn run(out: &Path) -> quaver_bake::bake::BakeReport {
    let scene = Scene::parse(SCENE, Path::new("tiny.toml")).unwrap();
    bake(&scene, Path::new("."), out, BakeOptions { shard: None, quiet: true }).unwrap()
}

#[test]
fn tiny_scene_bakes_opens_in_c_and_replays_the_simulation() {
    let out = scratch("tiny.qvp");
    let report = run(&out);
    println!("{}", report.to_text());
    let motion_modes = report.r - report.rest_modes;
    assert!(motion_modes >= 1 && report.captured[motion_modes - 1] >= 1.0 - 1e-5 || report.r == 8);
    assert!(report.continuation_irfs > 0, "no continuation chains were recorded");
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());

    // Every walk's first hit lands on the body at rest, as the run from rest does: both
    // walks take it from that run instead of simulating it again, and the portrait holds
    // no IRF the lookup could never play (ties go to the lowest index).
    assert_eq!(report.openings_reused, 2, "the walks simulated their first hit again");
    let portrait = Portrait::open(&bytes).unwrap();
    let (m, width) = (portrait.meta(), 2 * portrait.reduced_dim());
    assert_eq!((report.excitation_irfs + report.continuation_irfs) as u32, m.irf_count);
    for entry in 0..m.excitation_count + m.force_count {
        let (first, count) = portrait.entry_irfs(entry).unwrap();
        let starts: std::collections::BTreeSet<Vec<u32>> =
            portrait.start_states(first, count).unwrap().chunks_exact(width).map(|s| s.iter().map(|x| x.to_bits()).collect()).collect();
        assert_eq!(starts.len(), count as usize, "entry {entry}: two IRFs start from the same state");
    }

    // Through the C ABI.
    let mut handle = std::ptr::null();
    let mut info = qv_portrait_info::default();
    unsafe {
        assert_eq!(qv_portrait_open(bytes.as_ptr().cast(), bytes.len(), &mut handle), qv_status::QV_OK);
        assert_eq!(qv_portrait_get_info(handle, &mut info), qv_status::QV_OK);
    }
    assert_eq!(info.reduced_dim as usize, report.r);
    assert_eq!(info.trajectory_encoding, 2);

    // The simulation of one hit from rest, next to its playback.
    let scene = Scene::parse(SCENE, Path::new("tiny.toml")).unwrap();
    let mut sim = scene.build(Path::new(".")).unwrap().simulator;
    sim.solve_static().unwrap();
    let impulse: Vec<DVec3> =
        sim.rest_positions().iter().zip(sim.masses()).map(|(p, m)| if p.x >= 0.3 { DVec3::new(0.0, 0.0, 0.8 * m) } else { DVec3::ZERO }).collect();
    sim.apply_impulse(&impulse).unwrap();
    let portrait = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).unwrap();
    player.excite(0).unwrap();
    let vertices = portrait.meta().vertex_count as usize;
    let mut xyz = vec![0.0f32; 3 * vertices];
    let (mut err2, mut disp2) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        sim.step().unwrap();
        player.advance(portrait.meta().sample_dt_s).unwrap();
        player.positions(0, vertices as u32, &mut xyz).unwrap();
        for (v, (x, r)) in sim.positions().iter().zip(sim.rest_positions()).enumerate() {
            for a in 0..3 {
                err2 += (xyz[3 * v + a] as f64 - x[a]).powi(2);
                disp2 += (x[a] - r[a]).powi(2);
            }
        }
    }
    let relative = (err2 / disp2).sqrt();
    println!("replay of a sampled hit from rest: relative RMS error {relative:.2e}");
    // The basis misses ≤ 1e-5 of the energy (≈ 0.3% RMS) and fixed16 adds ≤ 2⁻¹⁵ of each
    // IRF's peak: together well under 1%.
    assert!(relative < 0.01, "playback strays {relative} from the simulation it tabulates");
}

#[test]
fn rerun_resumes_from_checkpoints_and_the_same_seed_gives_the_same_bytes() {
    let a = scratch("a.qvp");
    let b = scratch("b.qvp");
    let first = run(&a);
    assert_eq!(first.walks_resumed, 0);
    let resumed = run(&a);
    // Two walks and the one excitation from rest.
    assert_eq!(first.walks_run, 3);
    assert_eq!(resumed.walks_resumed, 3, "second run did not resume");
    assert_eq!(resumed.simulated_steps, first.simulated_steps);
    // The solver's work is reported for the steps this bake simulated, and only those.
    let (steps, work) = (first.effort_now.steps, first.effort_now.work);
    assert_eq!(steps, first.simulated_steps, "a fresh bake simulates every step it packs");
    assert!(work.newton_iterations >= steps && work.newton_iterations <= 20 * steps, "{work:?}");
    assert_eq!((work.gradient_fallbacks, work.regularised_factorizations), (0, 0), "a soft beam needs no fallbacks: {work:?}");
    assert_eq!(resumed.effort_now, Default::default());
    // Their time, split: every part of a Newton iteration took some, and together they
    // fit in the runs' own wall time (the rest is recording the trajectories).
    let t = first.effort_now.seconds;
    assert!(t.assembly_s > 0.0 && t.factorization_s > 0.0 && t.solve_s > 0.0 && t.line_search_s > 0.0, "{t:?}");
    assert!(t.total_s() <= first.run_seconds, "{t:?} over {} s of runs", first.run_seconds);
    let bytes_a = std::fs::read(&a).unwrap();
    run(&b);
    assert!(bytes_a == std::fs::read(&b).unwrap(), "same scene and seed, different portraits");
    // A shard samples only its runs (of the three, the second).
    let c = scratch("c.qvp");
    let scene = Scene::parse(SCENE, Path::new("tiny.toml")).unwrap();
    let shard = bake(&scene, Path::new("."), &c, BakeOptions { shard: Some((1, 2)), quiet: true }).unwrap();
    assert!(shard.shard_only && shard.walks_run == 1 && !c.exists());
    let merged = bake(&scene, Path::new("."), &c, BakeOptions { shard: None, quiet: true }).unwrap();
    assert_eq!(merged.walks_resumed, 1);
    assert!(bytes_a == std::fs::read(&c).unwrap(), "sharded and merged bake differs");
}

/// A unit cube of 5 tets as TetGen `.node` and `.ele` text, its far top corner moved
/// out along x by `stretch`.
fn cube_files(stretch: f64) -> (String, String) {
    let nodes =
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0 + stretch, 1.0, 1.0], [0.0, 1.0, 1.0]];
    let tets = [[1, 2, 4, 5], [2, 3, 4, 7], [2, 5, 6, 7], [4, 5, 7, 8], [2, 4, 5, 7]];
    let node: String = nodes.iter().enumerate().map(|(i, p)| format!("{} {} {} {}\n", i + 1, p[0], p[1], p[2])).collect();
    let ele: String = tets.iter().enumerate().map(|(i, t)| format!("{} {} {} {} {}\n", i + 1, t[0], t[1], t[2], t[3])).collect();
    (format!("8 3 0 0\n{node}"), format!("5 4 0\n{ele}"))
}

/// Checkpoints follow what the runs read, not the scene's text: a comment, another
/// output encoding, another basis cap and more walks resume every finished run (and run
/// only the new walk); the mesh edited behind the same path records them all again.
#[test]
fn checkpoints_outlive_edits_no_run_reads_but_not_an_edited_mesh() {
    let out = scratch("edits.qvp");
    let dir = out.parent().unwrap().join("edits");
    std::fs::create_dir_all(&dir).unwrap();
    let write_cube = |stretch: f64| {
        let (node, ele) = cube_files(stretch);
        std::fs::write(dir.join("cube.node"), node).unwrap();
        std::fs::write(dir.join("cube.ele"), ele).unwrap();
    };
    write_cube(0.0);
    let tets = SCENE
        .replace("kind = \"beam\"\nlength_m = 0.4\nwidth_m = 0.08\nheight_m = 0.08\ncells_through = 1", "kind = \"tets\"\npath = \"cube.node\"\nscale = 0.4");
    assert_ne!(tets, SCENE);
    let bake_text = |text: &str| {
        let scene = Scene::parse(text, &dir.join("cube.toml")).unwrap();
        bake(&scene, &dir, &out, BakeOptions { shard: None, quiet: true }).unwrap()
    };
    let first = bake_text(&tets);
    assert_eq!((first.walks_run, first.walks_resumed), (3, 0), "two walks and the hit from rest");

    let edited = format!("# the same body, hit the same way\n{}", tets.replace("walks = 2", "walks = 3").replace("max_r = 8", "max_r = 6"))
        .replace("encoding = \"fixed16\"", "encoding = \"f32\"");
    let again = bake_text(&edited);
    assert_eq!((again.walks_run, again.walks_resumed), (1, 3), "edits no run reads must not resample");
    assert_eq!(again.simulated_steps - again.effort_now.steps, first.simulated_steps);

    write_cube(0.05);
    let remeshed = bake_text(&edited);
    assert_eq!((remeshed.walks_run, remeshed.walks_resumed), (4, 0), "an edited mesh reused walks of the old body");
}

/// The scene error a library user matches on: the file, and the message naming the key.
fn scene_error(text: &str, file: &str) -> String {
    match Scene::parse(text, Path::new(file)) {
        Err(quaver_bake::error::Error::Scene { path, message }) => {
            assert_eq!(path, Path::new(file));
            let shown = quaver_bake::error::Error::Scene { path, message: message.clone() }.to_string();
            assert!(shown.starts_with(file), "{shown}");
            message
        }
        other => panic!("expected a scene error, got {:?}", other.map(|_| ())),
    }
}

#[test]
fn bad_scene_files_name_the_key_and_line() {
    let e = scene_error(&SCENE.replace("poisson_ratio", "poison_ratio"), "typo.toml");
    assert!(e.contains("poison_ratio") && e.contains("line"), "{e}");
    let e = scene_error(&SCENE.replace("duration_s = 0.4", "duration_s = \"long\""), "bad.toml");
    assert!(e.contains("line") && e.contains("duration_s"), "{e}");
    let missing = SCENE.replace("[[excitations]]\nname = \"tip\"", "[[excitations]]\nname = \"tip\"\nforce = \"storm\"");
    assert!(scene_error(&missing, "m.toml").contains("storm"));
    // An [output] key no section writer knows, and a value a writer does not take.
    let e = scene_error(&SCENE.replace("[output]", "[output]\nnormalz = true"), "o.toml");
    assert!(e.contains("output.normalz") && e.contains("normal_basis"), "{e}");
    let e = scene_error(&SCENE.replace("[output]", "[output]\nbounds = \"auto\""), "o.toml");
    assert!(e.contains("output.bounds"), "{e}");
    // Gravity and nothing to hold the body: refused before any static solve.
    let free = SCENE.replace("[[fixed]]\nshape = \"box\"\nmin = [-1.0, -1.0, -1.0]\nmax = [0.001, 1.0, 1.0]\n", "");
    assert_ne!(free, SCENE);
    let e = scene_error(&free, "free.toml");
    assert!(e.contains("gravity") && e.contains("no rest state"), "{e}");
}

#[test]
fn a_strength_range_bakes_one_palette_entry_per_level_after_the_declared_ones() {
    let ranged = SCENE.replace("duration_s = 0.4", "duration_s = 0.4\nstrength = [0.5, 2.0]\nstrength_levels = 3");
    let scene = Scene::parse(&ranged, Path::new("ranged.toml")).unwrap();
    let entries: Vec<(&str, f64, usize)> = scene.excitations.iter().map(|e| (e.name.as_str(), e.scale, e.family)).collect();
    assert_eq!(entries, [("tip", 1.0, 0), ("tip@0.5", 0.5, 0), ("tip@2", 2.0, 0)]);
    let out = scratch("ranged.qvp");
    bake(&scene, Path::new("."), &out, BakeOptions { shard: None, quiet: true }).unwrap();
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let p = Portrait::open(&bytes).unwrap();
    assert!(p.section(quaver::sections::strengths::TAG).is_some());
    assert_eq!(p.strength_range(0), Some((0.5, 2.0)));
    assert_eq!(p.find_excitation(b"tip@2"), Ok(2));
    let mut buffer = vec![0.0f32; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    player.excite_scaled(0, 1.5).unwrap();
    assert_eq!(player.state().partner().map(|(_, w)| w), Some(0.5), "1.5 lies halfway between the levels 1 and 2");

    // The strengths study on this near-linear beam: between the levels the blend is
    // close to superposition, where the snap and strength 1 miss by the strength ratio;
    // the second set's hits all lie outside the range and are counted as clamped.
    let setup = scene.build(Path::new(".")).unwrap();
    let study = quaver_bake::eval::strengths::strength_study(&scene, &setup, &bytes, 2).unwrap().expect("the scene has a range");
    println!("{}", study.markdown());
    let single = study.rows.iter().find(|r| r.draw == StrengthDraw::Inside && r.regime == Regime::Single).unwrap();
    let [blend, nearest, _, unit, _] = single.errors;
    assert!(blend < 0.5 * nearest && nearest < unit, "single hits from rest: blend {blend}, nearest {nearest}, strength 1 {unit}");
    for r in study.rows.iter().filter(|r| r.draw == StrengthDraw::Outside) {
        assert_eq!(r.clamped, r.hits, "{:?}", r.regime);
        if r.regime == Regime::Single {
            assert_eq!(r.errors[0], r.errors[1], "from rest, clamped, blend and snap play the end of the range");
        }
    }

    // The demo's push: 7 levels, geometric on each side of 1.
    let demo = Scene::parse(include_str!("../scenes/demo.toml"), Path::new("demo.toml")).unwrap();
    let push: Vec<f64> = demo.excitations.iter().filter(|e| e.family == 0).map(|e| (e.scale * 1000.0).round() / 1000.0).collect();
    assert_eq!(push, [1.0, 0.707, 0.5, 0.354, 0.25, 1.414, 2.0]);

    let e = scene_error(&SCENE.replace("duration_s = 0.4", "duration_s = 0.4\nstrength = [2.0, 1.0]"), "r.toml");
    assert!(e.contains("strength") && e.contains("tip"), "{e}");
    let e = scene_error(&SCENE.replace("duration_s = 0.4", "duration_s = 0.4\nstrength_levels = 3"), "r.toml");
    assert!(e.contains("strength_levels") && e.contains("range"), "{e}");
}

#[test]
fn the_built_in_demo_scene_parses() {
    let text = include_str!("../scenes/demo.toml");
    let scene = Scene::parse(text, Path::new("demo.toml")).unwrap();
    assert!(scene.excitations.len() >= 3 && !scene.obstacles.is_empty());
}

#[test]
fn eval_reports_error_against_run_time_for_each_regime() {
    let out = scratch("eval.qvp");
    run(&out);
    let scene = Scene::parse(SCENE, Path::new("tiny.toml")).unwrap();
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let evaluation = quaver_bake::eval::evaluate(&scene, Path::new("."), &bytes, 2).unwrap();
    println!("{}", evaluation.markdown());
    assert_eq!(evaluation.results.len(), 6);
    for r in &evaluation.results {
        assert!(r.relative_error.is_finite() && r.yardstick.is_finite() && r.pop_ratio.is_finite());
    }
    // A single hit from rest replays a sampled IRF: its error is the basis and the
    // fixed16 quantisation, a few per cent at most.
    let single: Vec<f64> = evaluation.results.iter().filter(|r| r.regime == quaver_bake::eval::Regime::Single).map(|r| r.relative_error).collect();
    assert!(single.iter().all(|&e| e < 0.05), "single-hit errors {single:?}");
    // The preview strip: the shaded mesh of the simulation (top row) and of the playback
    // (bottom row) at 4 moments, each covering its square with faces lit in several shades of its colour.
    let truth = quaver_bake::eval::prepare(&scene, &scene.build(Path::new(".")).unwrap(), evaluation.frame_dt_s, 1).unwrap();
    let svg = quaver_bake::eval::preview::preview_svg(&truth, &bytes, 2, 4).unwrap();
    let (pixels, width) = embedded_png(&svg);
    for (row, ramp) in [quaver_bake::raster::SIMULATION, quaver_bake::raster::PLAYBACK].into_iter().enumerate() {
        for panel in 0..4 {
            let square = (0..180).flat_map(|y| (0..180).map(move |x| (180 * row + y) * width + 180 * panel + x));
            let shades: Vec<(usize, usize)> = square.filter_map(|i| quaver_bake::raster::ramp_of(pixels[i])).collect();
            let distinct: std::collections::BTreeSet<usize> = shades.iter().map(|s| s.1).collect();
            assert!(shades.iter().all(|s| s.0 == ramp), "row {row} panel {panel}: another colour drawn");
            assert!(shades.len() > 180 * 180 / 20 && distinct.len() >= 3, "row {row} panel {panel}: {} pixels in {} shades", shades.len(), distinct.len());
        }
    }
    // The animation: one GIF frame per simulated frame, simulation and playback drawn.
    let gif = quaver_bake::eval::preview::preview_gif(&truth, &bytes, 2).unwrap();
    let mut decoder = gif::DecodeOptions::new();
    decoder.set_color_output(gif::ColorOutput::Indexed);
    let mut decoder = decoder.read_info(&gif[..]).unwrap();
    let mut count = 0;
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        let ramps: std::collections::BTreeSet<usize> = frame.buffer.iter().filter_map(|&i| quaver_bake::raster::ramp_of(i)).map(|s| s.0).collect();
        assert!(ramps.contains(&quaver_bake::raster::SIMULATION) && ramps.contains(&quaver_bake::raster::PLAYBACK), "frame {count} lacks a mesh");
        count += 1;
    }
    assert_eq!(count, truth.scripts[2].frames);
    // The normals study compares every way of shading against the triangle normals on
    // every frame; the ring frames are those normals, to rounding.
    let rows = quaver_bake::eval::normals::normals_study(&truth, &bytes).unwrap().expect("triangles");
    for row in &rows {
        let a = row.played;
        assert!(a.max_deg.is_finite() && a.mean_deg <= a.p95_deg && a.p95_deg <= a.max_deg && a.max_deg <= 180.0, "{row:?}");
        if row.method == quaver_bake::eval::normals::FRAMES {
            assert!(a.max_deg < 0.1, "{row:?}");
        }
    }
    let dir = scratch("eval-report");
    evaluation.write(&dir).unwrap();
    for f in ["report.md", "results.csv", "error_over_time.svg"] {
        assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 100, "{f} is empty");
    }
}

#[test]
fn sweeps_reuse_the_walks_and_the_player_survives_random_stress() {
    let out = scratch("sweep.qvp");
    let report = run(&out);
    let scene = Scene::parse(SCENE, Path::new("tiny.toml")).unwrap();
    let variants = quaver_bake::bake::standard_variants(&scene, report.r);
    let made = quaver_bake::bake::variants(&scene, scene.build(Path::new(".")).unwrap(), &out, &variants).unwrap().portraits;
    assert_eq!(made.len(), variants.len());
    // The full variant is the baked portrait itself; fewer modes give a smaller file.
    let bytes = std::fs::read(&out).unwrap();
    let full = made.iter().find(|(v, _)| v.label == format!("r={}", report.r)).unwrap();
    let truncated = made.iter().find(|(v, _)| v.label == "r=1").unwrap();
    assert!(truncated.1.as_ref().unwrap().len() < full.1.as_ref().unwrap().len());
    let f32_full = quaver_bake::bake::variants(
        &scene,
        scene.build(Path::new(".")).unwrap(),
        &out,
        &[quaver_bake::bake::Variant { encoding: quaver::Encoding::Fixed16, ..full.0.clone() }],
    )
    .unwrap()
    .portraits;
    assert!(f32_full[0].1.as_ref().unwrap() == &bytes, "the unmodified variant is not the baked portrait");
    // Player stress: random dt in [0, 0.1] s and excitations, never a NaN.
    let aligned = AlignedBytes::new(&bytes);
    let s = quaver_bake::eval::stress::stress(&aligned, 200_000, 9).unwrap();
    assert!(s.all_finite && s.excitations > 10_000);
    assert!(s.max_abs_q < 1e3, "state grew to {}", s.max_abs_q);
}

#[test]
fn a_baked_beam_has_outward_normals_and_bounds_that_hold_its_motion() {
    let out = scratch("shading.qvp");
    run(&out);
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let portrait = Portrait::open(&bytes).unwrap();
    let v = portrait.meta().vertex_count;
    let rest = portrait.rest_positions().to_vec();
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).unwrap();
    // On the undeformed beam (positions given: the rest shape) every normal points out
    // of the box: along +x at the free end, −z underneath, and so on; no vertex of this
    // one-cell-thick beam is interior, so none is zero.
    let mut normals = vec![0.0f32; 3 * v as usize];
    player.normals(Some(&rest), 0, v, &mut normals).unwrap();
    let (lo, hi) = rest.chunks_exact(3).fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut lo, mut hi), p| {
        (0..3).for_each(|a| {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        });
        (lo, hi)
    });
    let center: Vec<f32> = (0..3).map(|a| 0.5 * (lo[a] + hi[a])).collect();
    for (p, n) in rest.chunks_exact(3).zip(normals.chunks_exact(3)) {
        let outward: f32 = (0..3).map(|a| (p[a] - center[a]) * n[a]).sum();
        assert!(outward > 0.0, "normal {n:?} at {p:?} points into the beam");
    }
    let mut xyz = vec![0.0f32; 3 * v as usize];
    for frame in 0..200 {
        if frame % 25 == 0 {
            player.excite(0).unwrap();
        }
        player.advance(0.013).unwrap();
        player.positions(0, v, &mut xyz).unwrap();
        let b = player.bounds().unwrap();
        for p in xyz.chunks_exact(3) {
            assert!((0..3).all(|a| b[a] <= p[a] && p[a] <= b[a + 3]), "frame {frame}: {p:?} outside {b:?}");
        }
    }
}

#[test]
fn transfer_at_rest_is_the_ray_cast_truth_and_playback_stays_close_to_it() {
    let text = SCENE.replace(
        "[output]\n",
        "[[obstacles]]\nshape = \"plane\"\npoint = [0.0, 0.0, -0.3]\nnormal = [0.0, 0.0, 1.0]\n\n[transfer]\nrays = 256\nstates = 32\n\n[output]\ntransfer = true\n",
    );
    let scene = Scene::parse(&text, Path::new("shaded.toml")).unwrap();
    let out = scratch("shaded.qvp");
    let report = bake(&scene, Path::new("."), &out, BakeOptions { shard: None, quiet: true }).unwrap();
    let fit = report.transfer.clone().expect("transfer fitted");
    println!("{}", fit.line());
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let p = Portrait::open(&bytes).unwrap();
    let n = p.meta().vertex_count;
    let mut buffer = vec![0.0f32; Player::buffer_len(&p)];
    let player = Player::new(p, &mut buffer).unwrap();
    let mut played = vec![0.0f32; 4 * n as usize];
    player.transfer(0, n, quaver::transfer::Channels::All, &mut played).unwrap();
    let mut xyz = vec![0.0f32; 3 * n as usize];
    player.positions(0, n, &mut xyz).unwrap();
    // Truth with 16x the rays. The bake's 256 stratified rays per vertex leave an AO
    // error of at most 1/(2√256) = 0.031 standard deviation (binomial, p = 1/2): the
    // mean over vertices stays under it and no vertex strays past 4 of them.
    let setup = scene.build(Path::new(".")).unwrap();
    let triangles: Vec<[u32; 3]> = setup.triangles.iter().map(|t| t.map(|v| v as u32)).collect();
    let rays = quaver_bake::transfer::Rays { count: 4096, bent_normal: true };
    let truth = quaver_bake::transfer::transfer_at(&xyz, &triangles, &scene.obstacle_shapes(), rays);
    let errors: Vec<f32> = played.iter().step_by(4).zip(truth.iter().step_by(4)).map(|(a, b)| (a - b).abs()).collect();
    let mean = errors.iter().sum::<f32>() / errors.len() as f32;
    let worst = errors.iter().fold(0.0f32, |m, e| m.max(*e));
    println!("at rest against 4096 rays: AO error mean {mean:.4}, max {worst:.4}");
    assert!(mean < 0.031 && worst < 0.125, "at rest: AO error mean {mean}, max {worst}");
    // The floor 0.3 m down hides the lower half of every side's hemisphere.
    let side = truth.chunks_exact(4).filter(|c| c[3].abs() < 0.5).map(|c| c[0]).fold(1.0f32, f32::min);
    assert!(side < 0.8, "the floor occludes the sides: least AO {side}");

    // Playback against ray-cast truth on held-out scripts: under the 0.05.
    let truth = quaver_bake::eval::prepare(&scene, &setup, p.meta().sample_dt_s as f64, 1).unwrap();
    let study = quaver_bake::eval::transfer::transfer_study(&scene, &truth, &triangles, &bytes, 5).unwrap().expect("XFER stored");
    println!("{}", study.markdown());
    for row in &study.rows {
        assert!(row.ao_mean < 0.05, "{:?}: AO error {}", row.regime, row.ao_mean);
    }
    // The figure: the mesh shaded by AO, darker where the floor occludes it.
    let (pixels, _) = embedded_png(&study.svg);
    let greys: std::collections::BTreeSet<usize> =
        pixels.iter().filter_map(|&i| quaver_bake::raster::ramp_of(i)).filter(|s| s.0 == quaver_bake::raster::GREY).map(|s| s.1).collect();
    assert!(greys.len() >= 8, "AO figure in {} grey levels", greys.len());
    let gif = quaver_bake::eval::transfer::transfer_gif(&scene, &truth, &triangles, &bytes, 0).unwrap();
    assert!(gif.starts_with(b"GIF89a") && gif.len() > 1000, "transfer.gif: {} bytes", gif.len());
}

/// The palette indices and width of the PNG an SVG of `raster::labelled_svg` embeds.
fn embedded_png(svg: &str) -> (Vec<u8>, usize) {
    use base64::Engine;
    let start = svg.find("base64,").expect("an embedded PNG") + 7;
    let end = start + svg[start..].find('\'').unwrap();
    let png = base64::engine::general_purpose::STANDARD.decode(&svg[start..end]).unwrap();
    let mut decoder = png::Decoder::new(std::io::Cursor::new(png));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!(info.color_type, png::ColorType::Indexed);
    (pixels, info.width as usize)
}

#[test]
fn a_hit_between_two_excitations_blends_their_responses() {
    // A second excitation under the same (no) force: the tip struck sideways.
    let side = "\n[[excitations]]\nname = \"side\"\nregion = { shape = \"box\", min = [0.3, -1.0, -1.0], max = [1.0, 1.0, 1.0] }\ndelta_velocity_m_s = [0.0, 0.8, 0.0]\nduration_s = 0.4\n";
    let text = SCENE.replace("\n[sampling]", &format!("{side}\n[sampling]"));
    let scene = Scene::parse(&text, Path::new("mix.toml")).unwrap();
    let out = scratch("mix.qvp");
    bake(&scene, Path::new("."), &out, BakeOptions { shard: None, quiet: true }).unwrap();
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let setup = scene.build(Path::new(".")).unwrap();
    let study = quaver_bake::eval::mixes::mix_study(&scene, &setup, &bytes, 4).unwrap().expect("tip and side share a force");
    println!("{}", study.markdown());
    assert_eq!(study.pairs, [("tip".to_string(), "side".to_string())]);
    // From rest, on this near-linear beam, the blend is close to superposition where
    // the heavier side alone (the nearest baked weight without levels) misses the
    // lighter one's share of the impulse.
    let single = study.rows.iter().find(|r| r.regime == Regime::Single).unwrap();
    let [blend, heavier, _] = single.errors;
    assert!(blend < 0.5 * heavier, "single hits from rest: blend {blend}, heavier alone {heavier}");
    let snap_without_levels = heavier;
    // A scene whose excitations all switch to different forces has nothing to mix.
    let tiny = Scene::parse(SCENE, Path::new("tiny.toml")).unwrap();
    assert!(quaver_bake::eval::mixes::mix_study(&tiny, &tiny.build(Path::new(".")).unwrap(), &bytes, 1).unwrap().is_none());

    // The same pair with the half-way hit baked (a mix level): the player plays it at
    // w = 0.5 and blends it with either end in between; the study improves from rest.
    let levelled = text.replace("delta_velocity_m_s = [0.0, 0.8, 0.0]", "delta_velocity_m_s = [0.0, 0.8, 0.0]\nmix_with = \"tip\"\nmix_levels = 1");
    let scene = Scene::parse(&levelled, Path::new("levels.toml")).unwrap();
    let names: Vec<&str> = scene.excitations.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["tip", "side", "side+tip@0.5"]);
    let out = scratch("levels.qvp");
    let report = bake(&scene, Path::new("."), &out, BakeOptions { shard: None, quiet: true }).unwrap();
    assert!(report.from_rest.iter().any(|(e, _)| e == "side+tip@0.5"), "the level is recorded from rest: {:?}", report.from_rest);
    let levels = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let p = Portrait::open(&levels).unwrap();
    assert_eq!(p.mix_of(2), Some((1, 0, 0.5)));
    let (first, count) = p.entry_irfs(2).unwrap();
    let mut buffer = vec![0.0f32; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    player.excite_mix(0, 1, 0.5).unwrap();
    assert!(player.state().irf().is_some_and(|j| (first..first + count).contains(&j)) && player.state().partner().is_none(), "w = 0.5 plays the level");
    player.reset().unwrap();
    player.excite_mix(1, 0, 0.25).unwrap();
    assert_eq!(player.state().partner().map(|(_, w)| w), Some(0.5), "0.25 lies halfway between side (0) and the level (0.5)");
    let with_levels = quaver_bake::eval::mixes::mix_study(&scene, &scene.build(Path::new(".")).unwrap(), &levels, 4).unwrap().unwrap();
    println!("{}", with_levels.markdown());
    let [single, snap, _] = with_levels.rows.iter().find(|r| r.regime == Regime::Single).unwrap().errors;
    assert!(single < blend, "from rest with the level baked: {single}, without: {blend}");
    assert!(
        snap < snap_without_levels && single < snap,
        "the nearest weight is nearer with the level ({snap} against {snap_without_levels}), and the blend better still"
    );

    for (bad, what) in [
        ("mix_with = \"nothing\"", "names no other"),
        ("mix_with = \"side\"", "names no other"),
        ("mix_levels = 2", "mix_levels needs a mix_with"),
        ("mix_with = \"tip\"\nmix_levels = 0", "1 to 16"),
    ] {
        let e = scene_error(&text.replace("delta_velocity_m_s = [0.0, 0.8, 0.0]", &format!("delta_velocity_m_s = [0.0, 0.8, 0.0]\n{bad}")), "m.toml");
        assert!(e.contains(what) && e.contains("side"), "{bad}: {e}");
    }
    let e = scene_error(
        &text.replace("delta_velocity_m_s = [0.0, 0.8, 0.0]", "delta_velocity_m_s = [0.0, 0.8, 0.0]\nmix_with = \"tip\"\nforce = \"other\""),
        "m.toml",
    );
    assert!(e.contains("force"), "{e}");
}
