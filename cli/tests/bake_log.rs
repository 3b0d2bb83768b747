//! `quaver bake` as a farm or CI runs it, stderr to a file: a line at least every few
//! seconds per stage, and a preview bake whose walks the full bake resumes.

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The tiny beam of the pipeline tests with six walks and the lookup tuned, so every
/// stage runs.
fn scene(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../bake/tests/scenes/tiny_beam.toml"))
        .unwrap()
        .replace("walks = 2", "walks = 6")
        .replace("tuning_scripts = 0", "tuning_scripts = 2");
    let path = dir.join("beam.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `quaver bake` with stderr to a file (no terminal); returns stdout and stderr.
fn bake(scene: &Path, out: &Path, extra: &[&str]) -> (String, String) {
    let log = out.with_extension("log");
    let run = Command::new(env!("CARGO_BIN_EXE_quaver"))
        .arg("bake")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .args(extra)
        .env_remove("QUAVER_PROGRESS")
        .stderr(std::fs::File::create(&log).unwrap())
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stdout));
    (String::from_utf8(run.stdout).unwrap(), std::fs::read_to_string(&log).unwrap())
}

/// (seconds since start, text) of each `[  12.3 s] text` line.
fn log_lines(log: &str) -> Vec<(f64, String)> {
    log.lines()
        .map(|l| {
            let (clock, text) = l.strip_prefix('[').and_then(|l| l.split_once(" s] ")).unwrap_or_else(|| panic!("not a progress line: {l:?}"));
            (clock.trim().parse().unwrap(), text.to_string())
        })
        .collect()
}

/// Runs of the report's `(N runs simulated, M resumed` phrase.
fn runs(report: &str) -> (usize, usize) {
    let at = report.find(" runs simulated, ").expect("a time line");
    let simulated = report[..at].rsplit('(').next().unwrap().parse().unwrap();
    let resumed = report[at + 17..].split(' ').next().unwrap().parse().unwrap();
    (simulated, resumed)
}

#[test]
fn a_bake_logged_to_a_file_says_where_it_is_and_a_full_bake_resumes_its_preview() {
    let dir = scratch("bake_log");
    let scene = scene(&dir);
    let out = dir.join("beam.qvp");
    let (report, log) = bake(&scene, &out, &["--preview"]);
    assert!(report.contains("preview bake of") && report.contains("walks 6 -> 2") && report.contains("tuning_scripts 2 -> 0"), "{report}");
    // One hit from rest and two walks.
    assert_eq!(runs(&report), (3, 0), "{report}");
    assert!(!log.contains("tuning:"), "a preview does not tune:\n{log}");

    let (report, log) = bake(&scene, &out, &[]);
    // The full bake simulates only the four walks the preview left out.
    assert_eq!(runs(&report), (4, 3), "{report}");
    let lines = log_lines(&log);
    for stage in ["setup:", "sampling:", "reduction:", "tabulation:", "tuning: held-out scripts simulated", "tuning: candidates played", "packing:"] {
        assert!(lines.iter().any(|(_, l)| l.starts_with(stage) && l.contains("done in")), "no end of {stage:?} in:\n{log}");
    }
    // Counted stages say done/total and, once started, what is left.
    assert!(lines.iter().any(|(_, l)| l.starts_with("sampling: 0/")), "{log}");
    assert!(lines.iter().any(|(_, l)| l.starts_with("tuning: candidates played: 0/15 (0%)")), "{log}");
    // Never silent for longer than two of its periods.
    let period = 5.0;
    for pair in lines.windows(2) {
        assert!(pair[1].0 >= pair[0].0 && pair[1].0 - pair[0].0 <= 2.0 * period, "a gap of {:.1} s:\n{log}", pair[1].0 - pair[0].0);
    }
}
