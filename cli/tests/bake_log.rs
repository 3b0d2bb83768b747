//! `quaver bake` as a farm or CI runs it, stderr to a file: a line at least every few
//! seconds per stage, and a preview bake whose walks the full bake resumes, and what the
//! preview costs printed by `quaver eval --against`.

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
    let preview = dir.join("preview.qvp");
    std::fs::copy(&out, &preview).unwrap();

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

    // What the preview costs, on the full bake's scripts: the same errors as the
    // preview's own evaluation (the scripts depend only on the scene and its seed).
    // A file that is not a portrait is refused by name before anything is simulated.
    let refused = Command::new(env!("CARGO_BIN_EXE_quaver"))
        .arg("eval")
        .arg(&scene)
        .arg(&out)
        .arg("--out")
        .arg(dir.join("eval_refused"))
        .arg("--against")
        .arg(&scene)
        .output()
        .unwrap();
    let message = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success() && message.contains("beam.toml"), "{message}");
    assert!(!dir.join("eval_refused").exists(), "nothing is written for a refused --against");
    let against = eval(&scene, &out, &dir.join("eval_full"), Some(&preview));
    let own = eval(&scene, &preview, &dir.join("eval_preview"), None);
    let table = std::fs::read_to_string(dir.join("eval_full/against.md")).unwrap();
    assert!(against.contains(&table), "against.md is what eval printed:\n{against}");
    let rows: Vec<Vec<&str>> = table.lines().skip(2).map(|l| l.split('|').map(str::trim).collect()).collect();
    assert_eq!(rows.len(), 3, "one row per regime:\n{table}");
    for row in rows {
        let (regime, full, preview) = (row[1], percent(row[3]), percent(row[4]));
        assert!(full.is_finite() && preview.is_finite(), "{table}");
        for (text, value) in [(&against, full), (&own, preview)] {
            // report.md's row of the regime rounds the mean to 0.1 %.
            let reported = text.lines().find(|l| l.starts_with(&format!("| {regime} |"))).map(|l| percent(l.split('|').nth(3).unwrap().trim())).unwrap();
            assert!((reported - value).abs() <= 0.051, "{regime}: {value}% in against.md, {reported}% in its own report:\n{table}\n{text}");
        }
    }
}

/// Runs `quaver eval` with one script per regime and no stress; returns stdout.
fn eval(scene: &Path, portrait: &Path, out: &Path, against: Option<&Path>) -> String {
    let mut command = Command::new(env!("CARGO_BIN_EXE_quaver"));
    command.arg("eval").arg(scene).arg(portrait).arg("--out").arg(out).args(["--scripts", "1", "--stress", "0"]);
    if let Some(other) = against {
        command.arg("--against").arg(other);
    }
    let run = command.env("QUAVER_PROGRESS", "off").output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    String::from_utf8(run.stdout).unwrap()
}

fn percent(cell: &str) -> f64 {
    cell.trim_end_matches('%').parse().unwrap_or_else(|_| panic!("not a percentage: {cell:?}"))
}
