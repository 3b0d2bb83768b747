//! The `quaver` command line: inspect portraits and run the demo.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec};

#[derive(Parser)]
#[command(name = "quaver", version, about = "Bake, inspect and evaluate quaver portraits")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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

fn demo(out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    // Until the FEM bake pipeline lands, the demo portrait tabulates an analytic system
    // (damped oscillators in a random basis), so the player path can be seen end to end.
    println!("demo scene: analytic damped oscillators (the FEM demo scene comes with the bake pipeline)");
    let spec = SyntheticSpec::default();
    let (data, _) = synthetic(&spec);
    let bytes = pack::write(&data, PackOptions::default()).map_err(|e| e.to_string())?;
    let path = out.join("demo.qvp");
    std::fs::write(&path, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("wrote {} ({} bytes)", path.display(), bytes.len());
    let aligned = AlignedBytes::new(&bytes);
    let portrait = Portrait::open(&aligned).map_err(|s| s.to_string())?;
    print!("{}", quaver_bake::inspect::describe(&portrait));
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).map_err(|s| s.to_string())?;
    let vertices = portrait.meta().vertex_count;
    let mut xyz = vec![0.0f32; 3 * vertices as usize];
    let frames = 600;
    let mut peak: f32 = 0.0;
    let start = std::time::Instant::now();
    for frame in 0..frames {
        if frame % 90 == 0 {
            player.excite((frame / 90) % portrait.meta().excitation_count).map_err(|s| s.to_string())?;
        }
        player.advance(1.0 / 60.0).map_err(|s| s.to_string())?;
        player.positions(0, vertices, &mut xyz).map_err(|s| s.to_string())?;
        let rest = portrait.rest_positions();
        peak = xyz.iter().zip(rest).fold(peak, |m, (p, r)| m.max((p - r).abs()));
    }
    let per_frame = start.elapsed().as_secs_f64() / frames as f64;
    println!(
        "played {frames} frames at 60 Hz: largest displacement {peak:.4}, {:.2} us per frame (advance + {vertices} vertices)",
        per_frame * 1e6
    );
    Ok(())
}
