//! The `quaver` command line: inspect portraits and run the demo.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use quaver::Portrait;
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::bake::BakeOptions;
use quaver_bake::error::{self, Error};
use quaver_bake::scene::Scene;
use quaver_bake::studies;
use quaver_cli::view;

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
        /// A quick playable portrait: the full bake's first walks, no tuning, a lighter
        /// transfer; baking again without it resumes those walks.
        #[arg(long)]
        preview: bool,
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
        /// A second portrait of the same scene (a preview bake, say) played through the
        /// same scripts; its error next to PORTRAIT's goes to against.md.
        #[arg(long)]
        against: Option<PathBuf>,
    },
    /// Error against bake budget: bakes SCENE once at the most walks of --budgets
    /// (resumable) and scores the portrait each budget makes on the same held-out
    /// scripts; writes budget.md and budget.svg.
    Budget {
        scene: PathBuf,
        #[arg(long, default_value = "quaver-budget")]
        out: PathBuf,
        /// Walk counts, comma-separated.
        #[arg(long, default_value = "1,2,4,8,16", value_delimiter = ',')]
        budgets: Vec<usize>,
        /// Scripts per regime (single, sparse, dense).
        #[arg(long, default_value_t = 4)]
        scripts: usize,
        /// A portrait already baked from SCENE: its finished runs (OUT.qvp.bake/) are
        /// taken instead of simulated again.
        #[arg(long)]
        from: Option<PathBuf>,
    },
    /// Stability matrix: small variants of the demo scene across stiff and extreme
    /// settings, each baked and evaluated; writes a Markdown table.
    Stability {
        #[arg(long, default_value = "quaver-stability")]
        out: PathBuf,
    },
    /// Show a portrait's sections and their bytes, counts and parameters.
    Inspect { portrait: PathBuf },
    /// Play a portrait in the browser: a page on 127.0.0.1 that hits it and draws it
    /// through the real player (or, with --record, a scripted run written as PNGs).
    View {
        portrait: PathBuf,
        #[arg(long, default_value_t = 8642)]
        port: u16,
        /// Listen on another interface than 127.0.0.1 (anyone who reaches it can connect).
        #[arg(long, default_value = "127.0.0.1")]
        host: String,
        /// Open the page in the default browser.
        #[arg(long)]
        open: bool,
        /// The scene, for its obstacles (default: PORTRAIT with .toml, when it exists).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Page connections served at once.
        #[arg(long, default_value_t = 8)]
        max_connections: usize,
        /// Play this script of hits in a headless Chromium and write frames to --out.
        #[arg(long)]
        record: Option<PathBuf>,
        #[arg(long, default_value = "quaver-record")]
        out: PathBuf,
    },
    /// Write a portrait as a glTF 2.0 (.glb or .gltf) whose morph targets are its basis:
    /// it plays in any engine that plays blend shapes, weight i = q_i × weight_scale[i].
    Export {
        portrait: PathBuf,
        /// The glTF to write (.glb: one file; .gltf: with a .bin beside it).
        #[arg(long)]
        gltf: PathBuf,
        /// The scene, for its asset's materials and textures (default: PORTRAIT with
        /// .toml, when it exists).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// A script of hits (the format of `view --record`) played by the player into a
        /// glTF animation of the weights.
        #[arg(long)]
        script: Option<PathBuf>,
    },
    /// Measure the project's figures: the demo and its evaluation, written to one file
    /// (docs/RESULTS.md) with the machine and the date.
    Results {
        #[arg(long, default_value = "docs/RESULTS.md")]
        out: PathBuf,
        /// Where the demo is baked and evaluated.
        #[arg(long, default_value = "quaver-results")]
        work: PathBuf,
    },
    /// Build the built-in demo portrait into DIR, play it back and summarise.
    Demo {
        #[arg(long, default_value = "quaver-demo")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake { scene, out, shard, preview, quiet } => bake(&scene, &out, shard, preview, quiet),
        Command::Eval { scene, portrait, out, scripts, sweep, stress, against } => {
            eval(&scene, &portrait, &out, studies::Options { scripts, sweep, stress, against: against.as_deref() })
        }
        Command::Budget { scene, out, budgets, scripts, from } => budget(&scene, &out, &budgets, scripts, from.as_deref()),
        Command::Stability { out } => stability(&out),
        Command::Inspect { portrait } => inspect(&portrait),
        Command::View { portrait, port, host, open, scene, max_connections, record, out } => {
            let options = view::Options { host, port, max_connections, ..view::Options::default() };
            match record {
                Some(script) => view::record::record(&portrait, scene.as_deref(), &script, &out, &mut |line| println!("{line}")).map(|r| {
                    println!("wrote {} frames to {} and record.gif ({} bytes, the canvas at half size)", r.frames, out.display(), r.gif_bytes);
                    println!("page draw (reconstruction on the GPU, shading, waited for): {:.2} ms per frame, mean of 30", r.draw_ms);
                }),
                None => serve(&portrait, scene.as_deref(), options, open),
            }
        }
        Command::Export { portrait, gltf, scene, script } => {
            let scene = scene.or_else(|| Some(portrait.with_extension("toml")).filter(|p| p.is_file()));
            quaver_bake::export::run(&portrait, &gltf, scene.as_deref(), script.as_deref(), &mut |line| println!("{line}")).map(drop)
        }
        Command::Results { out, work } => quaver_bake::results::run(&out, &work, &mut |line| println!("{line}")),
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

fn bake(scene_path: &Path, out: &Path, shard: Option<(usize, usize)>, preview: bool, quiet: bool) -> Result<(), Error> {
    let mut scene = Scene::load(scene_path)?;
    if preview {
        let changed = scene.preview();
        println!(
            "preview bake of {}: {}",
            scene_path.display(),
            if changed.is_empty() { "the scene is already as light as a preview".to_string() } else { changed.join("; ") }
        );
        println!(
            "(the same command without --preview bakes in full and resumes these walks; keep a copy of this portrait and `quaver eval {} FULL.qvp --against PREVIEW.qvp` prints what the preview costs, regime by regime)",
            scene_path.display()
        );
    }
    let base = scene_path.parent().unwrap_or(Path::new("."));
    let report = quaver_bake::bake::bake(&scene, base, out, BakeOptions { shard, quiet })?;
    print!("{}", report.to_text());
    if !report.shard_only {
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn eval(scene_path: &Path, portrait_path: &Path, out: &Path, options: studies::Options<'_>) -> Result<(), Error> {
    let scene = Scene::load(scene_path)?;
    let base = scene_path.parent().unwrap_or(Path::new("."));
    studies::run(&scene, base, portrait_path, out, options, &mut |line| println!("{line}"))
}

fn budget(scene_path: &Path, out: &Path, budgets: &[usize], scripts: usize, from: Option<&Path>) -> Result<(), Error> {
    let scene = Scene::load(scene_path)?;
    let base = scene_path.parent().unwrap_or(Path::new("."));
    let points = studies::budget::run(&scene, base, out, budgets, scripts, from, &mut |line| println!("{line}"))?;
    let table = studies::budget::markdown(&points);
    print!("{table}");
    error::write(&out.join("budget.md"), &table)?;
    error::write(&out.join("budget.svg"), studies::budget::svg(&points))?;
    println!("wrote {}/budget.md, budget.svg", out.display());
    Ok(())
}

fn stability(out: &Path) -> Result<(), Error> {
    error::create_dir_all(out)?;
    let scene = Scene::parse(quaver_bake::demo::SCENE, Path::new("demo.toml"))?;
    println!("baking and evaluating the stability variants of the demo scene in {} ...", out.display());
    let rows = quaver_bake::stability::run(&scene, out);
    let table = quaver_bake::stability::markdown(&rows);
    print!("{table}");
    let path = out.join("stability.md");
    error::write(&path, &table)?;
    println!("wrote {}", path.display());
    Ok(())
}

fn inspect(path: &Path) -> Result<(), Error> {
    let bytes = AlignedBytes::new(&error::read(path)?);
    let portrait = Portrait::open(&bytes).map_err(|s| Error::player(path.display().to_string(), s))?;
    print!("{}", quaver_bake::inspect::describe(&portrait));
    Ok(())
}

fn serve(portrait: &Path, scene: Option<&Path>, options: view::Options, open: bool) -> Result<(), Error> {
    if !matches!(options.host.as_str(), "127.0.0.1" | "localhost" | "::1") {
        eprintln!("warning: serving on {}: anyone who can reach it can open the page and play the portrait", options.host);
    }
    let server = view::Server::bind(portrait, scene, options)?;
    let url = format!("http://{}/", server.local_addr());
    println!("quaver view: {} at {url} (Ctrl-C stops)", portrait.display());
    if open {
        open_browser(&url);
    }
    server.run();
    Ok(())
}

/// The platform's "open this URL" command; failing to start it is only a warning.
fn open_browser(url: &str) {
    let (program, args): (&str, Vec<&str>) = if cfg!(target_os = "macos") {
        ("open", vec![url])
    } else if cfg!(windows) {
        ("cmd", vec!["/C", "start", "", url])
    } else {
        ("xdg-open", vec![url])
    };
    if let Err(e) = std::process::Command::new(program).args(args).spawn() {
        eprintln!("warning: could not open a browser ({program}: {e}); open {url} yourself");
    }
}

fn demo(out: &Path) -> Result<(), Error> {
    quaver_bake::demo::run(out, &mut |line| println!("{line}"))
}
