//! The `quaver` command line: inspect portraits and run the demo.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::bake::BakeOptions;
use quaver_bake::eval;
use quaver_bake::scene::Scene;

#[derive(Parser)]
#[command(name = "quaver", version, about = "Bake, inspect and evaluate quaver portraits")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bake a scene file into a portrait (resumes from OUT.qvp.bake/ checkpoints).
    Bake {
        scene: PathBuf,
        #[arg(short, long)]
        out: PathBuf,
        /// Sample only shard I of N (I/N): checkpoints, no portrait. Merge by baking
        /// again without --shard once all shards' checkpoints are in OUT.qvp.bake/.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
        #[arg(long)]
        quiet: bool,
    },
    /// Error against run time: held-out scripts through the simulator and the player.
    Eval {
        scene: PathBuf,
        portrait: PathBuf,
        #[arg(long, default_value = "quaver-eval")]
        out: PathBuf,
        /// Scripts per regime (single, sparse, dense).
        #[arg(long, default_value_t = 4)]
        scripts: usize,
        /// Also sweep r, library size, quantisation and λ, from the walks the bake left
        /// in PORTRAIT.bake/ (no resimulation of the library).
        #[arg(long)]
        sweep: bool,
        /// Player stress: this many random advances (dt in [0, 0.1] s) and excitations.
        #[arg(long, default_value_t = 10_000_000)]
        stress: u64,
    },
    /// Stability matrix: small variants of the demo scene across stiff and extreme
    /// settings, each baked and evaluated; writes a Markdown table.
    Stability {
        #[arg(long, default_value = "quaver-stability")]
        out: PathBuf,
    },
    /// Show a portrait's sections and their bytes, counts and parameters.
    Inspect { portrait: PathBuf },
    /// Build the built-in demo portrait into DIR, play it back and summarise.
    Demo {
        #[arg(long, default_value = "quaver-demo")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake { scene, out, shard, quiet } => bake(&scene, &out, shard, quiet),
        Command::Eval { scene, portrait, out, scripts, sweep, stress } => eval(&scene, &portrait, &out, scripts, sweep, stress),
        Command::Stability { out } => stability(&out),
        Command::Inspect { portrait } => inspect(&portrait),
        Command::Demo { out } => demo(&out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let (i, n) = text.split_once('/').ok_or("expected I/N, e.g. 0/4")?;
    let (i, n): (usize, usize) = (i.parse().map_err(|_| "I is not a number")?, n.parse().map_err(|_| "N is not a number")?);
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: need 0 <= I < N"));
    }
    Ok((i, n))
}

fn bake(scene_path: &Path, out: &Path, shard: Option<(usize, usize)>, quiet: bool) -> Result<(), String> {
    let (scene, text) = Scene::load(scene_path)?;
    let base = scene_path.parent().unwrap_or(Path::new("."));
    let report = quaver_bake::bake::bake(&scene, &text, base, out, BakeOptions { shard, quiet })?;
    print!("{}", report.to_text());
    if !report.shard_only {
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// The first dense script: the hardest regime, shown and studied.
fn first_dense(truth: &eval::Truth) -> Option<usize> {
    truth.scripts.iter().position(|s| s.regime == eval::Regime::Dense)
}

/// The first dense script, simulation against playback: a strip of eight moments
/// (preview.svg) and the whole script as an animation (preview.gif).
fn write_previews(out: &Path, truth: &eval::Truth, bytes: &[u8]) -> Result<(), String> {
    let Some(dense) = first_dense(truth) else { return Ok(()) };
    let write = |name: &str, data: &[u8]| std::fs::write(out.join(name), data).map_err(|e| format!("{}: {e}", out.join(name).display()));
    write("preview.svg", eval::preview_svg(truth, bytes, dense, 8)?.as_bytes())?;
    write("preview.gif", &eval::preview_gif(truth, bytes, dense)?)
}

fn eval(scene_path: &Path, portrait_path: &Path, out: &Path, scripts: usize, sweep: bool, stress: u64) -> Result<(), String> {
    let (scene, text) = Scene::load(scene_path)?;
    let bytes = load(portrait_path)?;
    let base = scene_path.parent().unwrap_or(Path::new("."));
    let portrait = Portrait::open(&bytes).map_err(|s| format!("{}: {s}", portrait_path.display()))?;
    println!("simulating {} held-out scripts per regime (and each one frame late) ...", scripts);
    let truth = eval::prepare(&scene, base, portrait.meta().sample_dt_s as f64, scripts)?;
    let mut evaluation = eval::score(&truth, &bytes)?;
    // What the stored triangles buy over a linear normal basis (for GPU shading).
    if let (Some(dense), true) = (first_dense(&truth), portrait.triangles().is_some()) {
        evaluation.normal_basis = Some(eval::normal_basis_study(&truth, &bytes, dense)?);
    }
    evaluation.write(out)?;
    write_previews(out, &truth, &bytes)?;
    print!("{}", evaluation.markdown());
    if sweep {
        let variants = quaver_bake::bake::standard_variants(&scene, portrait.reduced_dim());
        let mut points = Vec::new();
        let sweep = quaver_bake::bake::variants(&scene, &text, base, portrait_path, &variants)?;
        for (variant, portrait_bytes) in sweep.portraits {
            match portrait_bytes {
                Ok(b) => {
                    let aligned = AlignedBytes::new(&b);
                    points.push(eval::SweepPoint::of(&variant.label, &eval::score(&truth, &aligned)?, b.len()));
                }
                Err(e) => println!("sweep {}: skipped ({e})", variant.label),
            }
        }
        points.push(eval::linear_modal_baseline(&truth, &scene, base, portrait.reduced_dim())?);
        println!("running the reduced nonlinear simulation baseline (r = {}) ...", sweep.basis.modes.len());
        points.push(eval::reduced_simulation_baseline(&truth, &scene, base, &sweep.basis.modes)?);
        let sim_ms = truth.simulator_ms_per_frame;
        print!("{}", eval::sweep_markdown(&points, sim_ms));
        for (name, text) in [
            ("sweep.md", eval::sweep_markdown(&points, sim_ms)),
            ("sweep.csv", eval::sweep_csv(&points, sim_ms)),
            ("error_vs_runtime.svg", eval::error_vs_runtime_svg(&points, sim_ms)),
        ] {
            std::fs::write(out.join(name), text).map_err(|e| format!("{}: {e}", out.join(name).display()))?;
        }
    }
    if stress > 0 {
        let s = eval::stress(&bytes, stress, scene.sampling.seed)?;
        println!(
            "player stress: {} advances (dt in [0, 0.1] s), {} excitations, {:.2} s: all finite {}, largest |q| {:.3e}",
            s.advances, s.excitations, s.seconds, s.all_finite, s.max_abs_q
        );
        if !s.all_finite {
            return Err("player stress produced a non-finite state".into());
        }
    }
    println!(
        "wrote {} (report.md, results.csv, error_over_time.svg, preview.svg, preview.gif{})",
        out.display(),
        if sweep { ", sweep.md, sweep.csv, error_vs_runtime.svg" } else { "" }
    );
    Ok(())
}

fn stability(out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let scene = Scene::parse(DEMO_SCENE, Path::new("demo.toml"))?;
    println!("baking and evaluating the stability variants of the demo scene in {} ...", out.display());
    let rows = quaver_bake::stability::run(&scene, out);
    let table = quaver_bake::stability::markdown(&rows);
    print!("{table}");
    let path = out.join("stability.md");
    std::fs::write(&path, &table).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

fn load(path: &Path) -> Result<AlignedBytes, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(AlignedBytes::new(&bytes))
}

fn inspect(path: &Path) -> Result<(), String> {
    let bytes = load(path)?;
    let portrait = Portrait::open(&bytes).map_err(|s| format!("{}: {s}", path.display()))?;
    print!("{}", quaver_bake::inspect::describe(&portrait));
    Ok(())
}

/// The demo scene file, built in so that `quaver demo` needs no files.
const DEMO_SCENE: &str = include_str!("../../bake/scenes/demo.toml");

fn demo(out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let scene_path = out.join("demo.toml");
    std::fs::write(&scene_path, DEMO_SCENE).map_err(|e| format!("{}: {e}", scene_path.display()))?;
    let scene = Scene::parse(DEMO_SCENE, &scene_path)?;
    let portrait_path = out.join("demo.qvp");
    println!("demo: baking {} (a soft plant swaying into a ball) ...", scene_path.display());
    let report = quaver_bake::bake::bake(&scene, DEMO_SCENE, out, &portrait_path, BakeOptions::default())?;
    print!("{}", report.to_text());
    let bytes = load(&portrait_path)?;
    let portrait = Portrait::open(&bytes).map_err(|s| format!("{}: {s}", portrait_path.display()))?;
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).map_err(|s| s.to_string())?;
    let vertices = portrait.meta().vertex_count;
    let mut xyz = vec![0.0f32; 3 * vertices as usize];
    let frames = 600u32;
    let mut peak: f32 = 0.0;
    let start = std::time::Instant::now();
    for frame in 0..frames {
        if frame % 90 == 0 {
            player.excite((frame / 90) % portrait.meta().excitation_count).map_err(|s| s.to_string())?;
        }
        player.advance(1.0 / 60.0).map_err(|s| s.to_string())?;
        player.positions(0, vertices, &mut xyz).map_err(|s| s.to_string())?;
        peak = xyz.iter().zip(portrait.rest_positions()).fold(peak, |m, (p, r)| m.max((p - r).abs()));
    }
    let per_frame = start.elapsed().as_secs_f64() / frames as f64;
    println!(
        "played {frames} frames at 60 Hz through the player: largest displacement {peak:.3} m, {:.2} us per frame (advance + {vertices} vertices)",
        per_frame * 1e6
    );
    println!("portrait: {}", portrait_path.display());
    println!("quick evaluation (1 held-out script per regime; `quaver eval` runs more):");
    let truth = eval::prepare(&scene, out, portrait.meta().sample_dt_s as f64, 1)?;
    let evaluation = eval::score(&truth, &bytes)?;
    evaluation.write(out)?;
    write_previews(out, &truth, &bytes)?;
    print!("{}", evaluation.markdown());
    let s = eval::stress(&bytes, 1_000_000, scene.sampling.seed)?;
    println!(
        "player stress: {} random advances and {} excitations in {:.2} s: all finite {}, largest |q| {:.3e}",
        s.advances, s.excitations, s.seconds, s.all_finite, s.max_abs_q
    );
    println!("wrote {}/report.md, results.csv, error_over_time.svg, preview.svg, preview.gif", out.display());
    Ok(())
}
