//! The evaluation as people read it: a Markdown table per regime with the run times,
//! a CSV of every script, and an SVG of error over time.

use std::path::Path;

use super::score::{percentile, Evaluation, ScriptResult};
use super::script::Regime;
use crate::error::Result;

impl Evaluation {
    /// The Markdown report: one row per regime, then the run times.
    pub fn markdown(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| regime | scripts | rel. RMS error (mean) | p95 | max | RMS error (m) | 1-frame-late yardstick | error / yardstick | pop ratio (max) |"
        );
        let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
        for regime in Regime::ALL {
            let rows: Vec<&ScriptResult> = self.results.iter().filter(|r| r.regime == regime).collect();
            if rows.is_empty() {
                continue;
            }
            let mut errors: Vec<f64> = rows.iter().map(|r| r.relative_error).collect();
            let mean = errors.iter().sum::<f64>() / errors.len() as f64;
            let yard = rows.iter().map(|r| r.yardstick).sum::<f64>() / rows.len() as f64;
            let metres = rows.iter().map(|r| r.rms_error_m).sum::<f64>() / rows.len() as f64;
            let pops = rows.iter().map(|r| r.pop_ratio).fold(0.0, f64::max);
            let p95 = percentile(&mut errors, 0.95);
            let max = errors.iter().copied().fold(0.0, f64::max);
            let _ = writeln!(
                s,
                "| {} | {} | {:.1}% | {:.1}% | {:.1}% | {:.2e} | {:.1}% | {:.2} | {:.2} |",
                regime.name(),
                rows.len(),
                100.0 * mean,
                100.0 * p95,
                100.0 * max,
                metres,
                100.0 * yard,
                mean / yard.max(1e-300),
                pops
            );
        }
        let t = &self.timings;
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "run time per frame ({} vertices, r = {}, frame dt {:.4} s): player {:.0} ns (advance and lookups), reconstruction {:.0} ns, full simulator {:.2} ms; the player is {:.0}x faster. Played again back to back (caches warm): {:.0} + {:.0} ns, {:.0}x",
            self.vertices,
            self.r,
            self.frame_dt_s,
            t.player_ns_per_frame,
            t.reconstruction_ns_per_frame,
            t.simulator_ms_per_frame,
            1e6 * t.simulator_ms_per_frame / (t.player_ns_per_frame + t.reconstruction_ns_per_frame).max(1e-9),
            t.hot_player_ns_per_frame,
            t.hot_reconstruction_ns_per_frame,
            1e6 * t.simulator_ms_per_frame / (t.hot_player_ns_per_frame + t.hot_reconstruction_ns_per_frame).max(1e-9)
        );
        if let Some(rows) = &self.normals {
            let _ = write!(s, "\nnormals and tangents against the triangle normals (honouring the asset's hard edges and UV seams) of the played and of the simulated mesh, every script:\n{}", super::normals::markdown(rows));
        }
        s
    }

    pub fn csv(&self) -> String {
        let mut s = String::from("regime,script,relative_error,rms_error_m,yardstick,pop_ratio\n");
        for r in &self.results {
            s += &format!("{:?},{},{:.6},{:.6e},{:.6},{:.4}\n", r.regime, r.index, r.relative_error, r.rms_error_m, r.yardstick, r.pop_ratio);
        }
        s
    }

    /// SVG plot, for the first script of each regime, of the playback error over time
    /// (solid) next to the simulation's own displacement from rest (dashed), in mm.
    pub fn error_over_time_svg(&self) -> String {
        let colours = ["#1f77b4", "#2ca02c", "#d62728"];
        let series: Vec<(&str, &str, &ScriptResult)> = Regime::ALL
            .iter()
            .zip(colours)
            .filter_map(|(&regime, colour)| self.results.iter().find(|r| r.regime == regime).map(|r| (regime.name(), colour, r)))
            .collect();
        let frames = series.iter().map(|s| s.2.error_over_time.len()).max().unwrap_or(1).max(2);
        let top_m = series
            .iter()
            .flat_map(|s| s.2.error_over_time.iter().chain(&s.2.displacement_over_time).copied())
            .filter(|x| x.is_finite())
            .fold(1e-6f64, f64::max);
        let (w, h, left, bottom) = (760.0, 380.0, 70.0, 45.0);
        let seconds = (frames - 1) as f64 * self.frame_dt_s;
        let x = |f: usize| left + (w - left - 20.0) * f as f64 / (frames - 1) as f64;
        let y = |m: f64| (h - bottom) - (h - bottom - 20.0) * (m.min(top_m) / top_m);
        let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n");
        svg += &format!(
            "<line x1='{left}' y1='{}' x2='{}' y2='{}' stroke='black'/><line x1='{left}' y1='20' x2='{left}' y2='{}' stroke='black'/>\n",
            h - bottom,
            w - 20.0,
            h - bottom,
            h - bottom
        );
        for k in 0..=4 {
            let m = top_m * k as f64 / 4.0;
            svg += &format!("<text x='{}' y='{}' text-anchor='end'>{:.1}</text>\n", left - 5.0, y(m) + 4.0, 1e3 * m);
            let t = seconds * k as f64 / 4.0;
            let fx = left + (w - left - 20.0) * k as f64 / 4.0;
            svg += &format!("<text x='{fx}' y='{}' text-anchor='middle'>{t:.1}</text>\n", h - bottom + 15.0);
        }
        svg += &format!("<text x='{}' y='{}' text-anchor='middle'>time (s)</text>\n", (w + left) / 2.0, h - 8.0);
        svg += &format!("<text x='18' y='{}' transform='rotate(-90 18 {})' text-anchor='middle'>mass-weighted RMS (mm)</text>\n", h / 2.0, h / 2.0);
        for (i, (name, colour, r)) in series.iter().enumerate() {
            let line = |values: &[f64]| values.iter().enumerate().map(|(f, &m)| format!("{:.1},{:.1}", x(f), y(m))).collect::<Vec<_>>().join(" ");
            svg += &format!("<polyline fill='none' stroke='{colour}' stroke-width='1' stroke-dasharray='4 3' points='{}'/>\n", line(&r.displacement_over_time));
            svg += &format!("<polyline fill='none' stroke='{colour}' stroke-width='2' points='{}'/>\n", line(&r.error_over_time));
            let label = name.replace('<', "&lt;").replace('>', "&gt;");
            svg += &format!("<text x='{}' y='{}' fill='{colour}'>{label}</text>\n", w - 230.0, 35.0 + 15.0 * i as f64);
        }
        svg += &format!("<text x='{}' y='{}' fill='#444'>solid: playback error; dashed: motion</text>\n", w - 230.0, 35.0 + 15.0 * series.len() as f64);
        svg + "</svg>\n"
    }

    /// Writes report.md, results.csv and error_over_time.svg into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        crate::error::create_dir_all(dir)?;
        for (name, text) in [("report.md", self.markdown()), ("results.csv", self.csv()), ("error_over_time.svg", self.error_over_time_svg())] {
            crate::error::write(&dir.join(name), text)?;
        }
        Ok(())
    }
}
