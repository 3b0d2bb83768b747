//! `quaver results --out docs/RESULTS.md`: the project's figures, measured, not written by
//! hand. It bakes and plays the demo (`quaver demo`), evaluates it on four held-out scripts
//! per regime (`quaver eval`), and writes what both print under a header that names the
//! machine, the build and the date, so the numbers and the prose cannot drift apart.

use std::path::Path;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use crate::error::Result;

/// The civil date (UTC) of a Unix time, YYYY-MM-DD.
fn date(seconds: u64) -> String {
    // Howard Hinnant's days-to-civil algorithm.
    let z = (seconds / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}")
}

/// What this machine is: the CPU model, its threads, the OS.
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| t.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string()));
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{} ({threads} threads), {} {}", cpu.unwrap_or_else(|| "unknown CPU".into()), std::env::consts::OS, std::env::consts::ARCH)
}

/// Runs the demo and its evaluation in `work` and writes RESULTS.md at `out`.
pub fn run(out: &Path, work: &Path, log: &mut dyn FnMut(&str)) -> Result<()> {
    let started = Instant::now();
    let now = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let mut demo = Vec::new();
    crate::demo::run(work, &mut |line| {
        log(line);
        demo.push(line.to_string());
    })?;
    let scene_path = work.join("demo.toml");
    let scene = crate::scene::Scene::load(&scene_path)?;
    let mut eval = Vec::new();
    let options = crate::studies::Options { scripts: 4, sweep: false, stress: 1_000_000, against: None };
    crate::studies::run(&scene, work, &work.join("demo.qvp"), &work.join("eval"), options, &mut |line| {
        log(line);
        eval.push(line.to_string());
    })?;
    // The pictures beside the text, in img/results/ next to `out`.
    let pictures = out.parent().unwrap_or(Path::new(".")).join("img/results");
    crate::error::create_dir_all(&pictures)?;
    let mut shown = Vec::new();
    for (name, what) in [
        ("preview.svg", "the first dense script: the simulation (top) and the playback (bottom) at eight moments"),
        ("preview.gif", "the same script in real time, simulation left, playback right"),
        ("error_over_time.svg", "the error of every script over time"),
        ("methods.svg", "the error each run-time method buys against its time per frame, regime by regime"),
        ("transfer.svg", "ambient occlusion, ray-cast against played, where they differ most"),
    ] {
        let from = work.join("eval").join(name);
        if from.exists() {
            crate::error::write(&pictures.join(name), crate::error::read(&from)?)?;
            shown.push(format!("![{what}](img/results/{name})\n\n*{name}: {what}.*\n"));
        }
    }
    let mut text = String::new();
    text += "# Results\n\n";
    text += &format!(
        "Written by `quaver results --out docs/RESULTS.md` on {} on {}, build {} ({} profile), in {:.0} s; re-run it whenever a change moves a figure. Timings are of this machine at that moment (a shared machine: compare ratios within one run).\n\n",
        date(now),
        machine(),
        env!("CARGO_PKG_VERSION"),
        if cfg!(debug_assertions) { "debug" } else { "release" },
        started.elapsed().as_secs_f64()
    );
    text += "## The demo: `quaver demo --out DIR`\n\nBakes `bake/scenes/demo.toml` (a soft plant clamped at its base, pushed into a ball, flicked, blown by a gust), plays it back and evaluates it on one held-out script per regime.\n\n";
    text += &format!("```text\n{}\n```\n\n", demo.join("\n").trim_end());
    text += "## Its evaluation: `quaver eval DIR/demo.toml DIR/demo.qvp --scripts 4`\n\n";
    text += &shown.join("\n");
    text += &format!("\n```text\n{}\n```\n\n", eval.join("\n").trim_end());
    text += "## Not run by this command\n\nThe criterion benchmarks (each prints its own table): `cargo bench -p quaver --bench player`, `--bench reconstruct`, `--bench lookup`, and `cargo bench -p quaver-bake --bench sim_step`. The judges of the glTF export (Khronos glTF-Validator, three.js, Blender) run in `cargo test` (`cli/tests/export.rs`, `cli/tests/blender_addon.rs`) and print their figures there.\n";
    crate::error::write(out, text)?;
    log(&format!("wrote {} ({:.0} s)", out.display(), started.elapsed().as_secs_f64()));
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn dates_are_civil_dates() {
        assert_eq!(super::date(0), "1970-01-01");
        assert_eq!(super::date(951_782_400), "2000-02-29");
        assert_eq!(super::date(1_798_243_200), "2026-12-26");
    }
}
