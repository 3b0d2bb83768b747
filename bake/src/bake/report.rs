//! What a bake did, stage by stage, and what the report says of its input and its
//! quantisation.

use quaver::{Encoding, Portrait};

use crate::aligned::AlignedBytes;
use crate::pack::PortraitData;
use crate::sample::Effort;
use crate::scene::{Scene, Setup};

/// What a bake did, stage by stage.
#[derive(Clone, Debug, Default)]
pub struct BakeReport {
    /// What simulated it (`Simulator::summary`).
    pub simulator: String,
    pub render_vertices: usize,
    /// The render asset's primitives and what of it was kept or left out, the up axis
    /// and gravity used, and any warning about them: one line each.
    pub input: Vec<String>,
    pub seconds_setup: f64,
    pub seconds_sampling: f64,
    pub seconds_reduction: f64,
    pub seconds_tabulation: f64,
    /// The steps simulated by this bake (not resumed) and their Newton work, and the sum
    /// of its runs' own wall times: over `seconds_sampling`, the speed-up the parallel
    /// runs achieved.
    pub effort_now: Effort,
    pub run_seconds: f64,
    /// Runs (walks and hits from rest) simulated in this bake, and resumed from
    /// checkpoints.
    pub walks_run: usize,
    pub walks_resumed: usize,
    /// The (excitation, force) pairs recorded from rest, by name.
    pub from_rest: Vec<(String, String)>,
    pub simulated_steps: usize,
    /// Samples (of walks simulated in this run) with a vertex inside the contact band.
    pub contact_samples: usize,
    pub excitation_irfs: usize,
    pub continuation_irfs: usize,
    /// IRFs left out because an earlier IRF of their entry starts from the same state.
    pub repeated_irfs: usize,
    /// Walks (simulated in this bake) that took their first hit from the run of that
    /// excitation from rest instead of simulating it again.
    pub openings_reused: usize,
    pub r: usize,
    /// Modes spanning the rest states (the rest are PCA modes of the motion).
    pub rest_modes: usize,
    /// Captured fraction of the motion's energy for 1, 2, … PCA modes.
    pub captured: Vec<f64>,
    /// How r was chosen: for all the motion, or raised for a hit from rest (its group an
    /// index into `from_rest`).
    pub rank_choice: crate::reduce::RankChoice,
    pub tau_c_s: f32,
    pub lambda_per_s: f32,
    /// Largest decoding error of each encoding, relative to the RMS of q.
    pub quantisation: Vec<(Encoding, f64)>,
    /// What an f16 basis (`[output] basis = "blocked-f16"`) would cost in positions over
    /// every stored sample: (max m, RMS m, RMS relative to the RMS motion).
    pub basis_f16: (f64, f64, f64),
    /// The lookup candidates scored on the tuning scripts, best first, and the coverage
    /// of each regime (empty: no tuning scripts, the rules of thumb were kept).
    pub tuning: crate::tune::Tuning,
    /// The radiance transfer's fit, when the scene asks for it.
    pub transfer: Option<crate::transfer::TransferReport>,
    pub sections: Vec<(String, u64)>,
    pub portrait_bytes: usize,
    /// True when only a shard was sampled (no portrait written).
    pub shard_only: bool,
}

/// What the report says of the input: each primitive of a render asset (vertices,
/// triangles, material, attributes kept), what was left out, the up axis and gravity.
pub(super) fn input_lines<S>(scene: &Scene, setup: &Setup<S>) -> Vec<String> {
    let mut lines = Vec::new();
    if let Some(asset) = &setup.asset {
        lines.push(format!("asset {}: {} primitives, {} materials", asset.path.display(), asset.primitives.len(), asset.materials.len()));
        lines.extend(asset.describe().into_iter().map(|l| format!("  {l}")));
        let (render, notes) = asset.render_mesh();
        let mut kept = vec!["POSITION".to_string()];
        kept.extend(render.normals.as_ref().map(|_| "NORMAL".to_string()));
        kept.extend(render.tangents.as_ref().map(|_| "TANGENT".to_string()));
        kept.extend((0..render.texcoords.len()).map(|s| format!("TEXCOORD_{s}")));
        kept.extend(render.colors.as_ref().map(|_| "COLOR_0".to_string()));
        lines.push(format!(
            "  kept for the portrait (where [output] does not turn them off): {}, and the {} primitives' material ranges",
            kept.join(" "),
            render.primitives.len()
        ));
        lines.extend(asset.notes.iter().chain(&notes).map(|n| format!("  left out: {n}")));
    }
    lines.push(scene.up_and_gravity());
    lines.extend(scene.up_warning());
    lines
}

/// Position error of the basis rounded to f16, over every stored sample of every IRF:
/// (max m, RMS m, RMS relative to the RMS displacement U q).
pub(super) fn basis_f16_error(data: &PortraitData) -> (f64, f64, f64) {
    let r = data.reduced_dim;
    let rounded: Vec<f64> = data.basis.iter().map(|&u| half::f16::from_f32(u).to_f32() as f64).collect();
    let (mut worst, mut err2, mut motion2, mut count) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for q in data.irfs.iter().flat_map(|irf| irf.q.chunks_exact(r)) {
        for (row, half_row) in data.basis.chunks_exact(3 * r).zip(rounded.chunks_exact(3 * r)) {
            for a in 0..3 {
                let (mut exact, mut approx) = (0.0f64, 0.0f64);
                for i in 0..r {
                    exact += row[3 * i + a] as f64 * q[i] as f64;
                    approx += half_row[3 * i + a] * q[i] as f64;
                }
                worst = worst.max((approx - exact).abs());
                err2 += (approx - exact).powi(2);
                motion2 += exact * exact;
                count += 1;
            }
        }
    }
    let n = count.max(1) as f64;
    ((worst), (err2 / n).sqrt(), (err2 / motion2.max(1e-300)).sqrt())
}

/// Largest |decoded − stored| over all trajectory values, relative to RMS q.
pub(super) fn quantisation_error(data: &PortraitData, bytes: &[u8]) -> f64 {
    let aligned = AlignedBytes::new(bytes);
    let Ok(p) = Portrait::open(&aligned) else { return f64::NAN };
    let r = data.reduced_dim;
    let mut row = vec![0.0f32; r];
    let (mut worst, mut sum2, mut count) = (0.0f64, 0.0f64, 0usize);
    // The writer orders IRFs by palette entry, stably: the same order here.
    let mut order: Vec<usize> = (0..data.irfs.len()).collect();
    order.sort_by_key(|&j| data.irfs[j].entry);
    for (k, &j) in order.iter().enumerate() {
        let (k, irf) = (k as u32, &data.irfs[j]);
        for (s, want) in irf.q.chunks_exact(r).enumerate() {
            if p.sample(k, s as u32, false, &mut row) {
                for (a, b) in row.iter().zip(want) {
                    worst = worst.max((a - b).abs() as f64);
                    sum2 += (*b as f64).powi(2);
                    count += 1;
                }
            }
        }
    }
    worst / (sum2 / count.max(1) as f64).sqrt().max(1e-300)
}

impl BakeReport {
    /// The report as Markdown-ish text for the terminal and for files.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        for line in &self.input {
            let _ = writeln!(s, "{line}");
        }
        let _ = writeln!(s, "mesh: {}, {} render vertices", self.simulator, self.render_vertices);
        let _ = writeln!(
            s,
            "time: setup {:.1} s, sampling {:.1} s ({} runs simulated, {} resumed, {} steps), reduction {:.1} s, tabulation {:.1} s",
            self.seconds_setup,
            self.seconds_sampling,
            self.walks_run,
            self.walks_resumed,
            self.simulated_steps,
            self.seconds_reduction,
            self.seconds_tabulation
        );
        if self.effort_now.steps > 0 {
            let _ = writeln!(
                s,
                "sampling throughput: {:.0} steps/s; runs overlapped {:.2}x on {} threads (sum of run times {:.1} s over {:.1} s: an upper bound on the speed-up, runs sharing cores run slower); {} walks took their first hit from its run from rest instead of simulating it",
                self.effort_now.steps as f64 / self.seconds_sampling.max(1e-9),
                self.run_seconds / self.seconds_sampling.max(1e-9),
                rayon::current_num_threads(),
                self.run_seconds,
                self.seconds_sampling,
                self.openings_reused
            );
            let (e, steps) = (&self.effort_now.work, self.effort_now.steps);
            let per_step = |n: usize| n as f64 / steps.max(1) as f64;
            let _ = writeln!(
                s,
                "solver, over those steps: {:.2} Newton iterations a step, {:.2} factorisations a step, {:.2} conjugate-gradient iterations a step (preconditioned with the last factor), {:.2} chord steps a step (the last factor reused near the solution); {} line-search halvings, {} factorisations regularised by a diagonal shift, {} gradient fallbacks",
                per_step(e.newton_iterations),
                per_step(e.factorizations),
                per_step(e.inner_iterations),
                per_step(e.chord_steps),
                e.line_search_halvings,
                e.regularised_factorizations,
                e.gradient_fallbacks
            );
            let t = &self.effort_now.seconds;
            let part = |s: f64| format!("{s:.2} s ({:.0} %)", 100.0 * s / self.run_seconds.max(1e-9));
            let _ = writeln!(
                s,
                "solver time, over the runs' {:.2} s: assembly {}, factorisations {}, solves {}, conjugate gradients {}, stiffness damping's matrix {}, line search {}, chord steps {}; the rest, {}, is recording and the runs' own work",
                self.run_seconds,
                part(t.assembly_s),
                part(t.factorization_s),
                part(t.solve_s),
                part(t.inner_s),
                part(t.damping_s),
                part(t.line_search_s),
                part(t.chord_s),
                part(self.run_seconds - t.total_s())
            );
        }
        if self.shard_only {
            let _ = writeln!(s, "shard sampled; run the bake without --shard once every shard is done to merge");
            return s;
        }
        let _ = writeln!(
            s,
            "IRFs: {} excitation, {} continuation ({} left out: they start where an earlier IRF of their entry starts, so the lookup never plays them); {} samples in contact (walks simulated this run)",
            self.excitation_irfs, self.continuation_irfs, self.repeated_irfs, self.contact_samples
        );
        let motion = self.r - self.rest_modes;
        let captured: Vec<String> = self.captured.iter().take(motion + 3).enumerate().map(|(i, c)| format!("{}: {:.5}", i + 1, c)).collect();
        let raised = match self.rank_choice.raised_by.and_then(|(hit, _)| self.from_rest.get(hit)) {
            Some((e, k)) => format!(": {} for all the motion, {motion} for {e} at rest under {k} to keep as much of its own", self.rank_choice.overall),
            None => String::new(),
        };
        let _ = writeln!(
            s,
            "reduction: r = {} ({} spanning the rest states, {} of the motion{raised}); motion energy captured by 1, 2, ... modes {}",
            self.r,
            self.rest_modes,
            motion,
            captured.join(", ")
        );
        let _ = writeln!(s, "lookup: tau_c {:.4} s, lambda {:.3} /s", self.tau_c_s, self.lambda_per_s);
        if let Some(chosen) = self.tuning.chosen() {
            let best_resolved = self.tuning.candidates.iter().find(|c| c.resolved());
            let why = match best_resolved {
                _ if chosen.resolved() => format!("{:.2} points better than the rules of thumb, +/- {:.2}", -100.0 * chosen.gain, 100.0 * chosen.gain_error),
                Some(best) => format!(
                    "the rules of thumb: tau_c {:.4} s, lambda {:.3} /s scored {:.2} points better, +/- {:.2}, but on {} scripts a regime (fewer than {}) only a gain of {:.0}% of the error replaces them",
                    best.tau_c_s,
                    best.lambda_per_s,
                    -100.0 * best.gain,
                    100.0 * best.gain_error,
                    self.tuning.per_regime,
                    crate::tune::MIN_SCRIPTS_TO_CHOOSE,
                    100.0 * crate::tune::DECISIVE_GAIN
                ),
                None => format!("the rules of thumb: no candidate better by more than {} standard errors", crate::tune::RESOLVED),
            };
            let _ = writeln!(
                s,
                "lookup tuned on held-out scripts ({why}): mean relative error {:.2}% (single {:.2}%, sparse {:.2}%, dense {:.2}%); every candidate (tau_c s, lambda /s: mean error):",
                100.0 * chosen.mean,
                100.0 * chosen.regimes[0],
                100.0 * chosen.regimes[1],
                100.0 * chosen.regimes[2]
            );
            let mut grid: Vec<&crate::tune::Candidate> = self.tuning.candidates.iter().collect();
            grid.sort_by(|a, b| a.tau_c_s.total_cmp(&b.tau_c_s).then(a.lambda_per_s.total_cmp(&b.lambda_per_s)));
            for row in grid.chunk_by(|a, b| a.tau_c_s == b.tau_c_s) {
                let cells: Vec<String> = row.iter().map(|c| format!("{:.3}: {:.2}%", c.lambda_per_s, 100.0 * c.mean)).collect();
                let _ = writeln!(s, "  tau_c {:.4}: {}", row[0].tau_c_s, cells.join(", "));
            }
        }
        for (e, err) in &self.quantisation {
            let _ = writeln!(s, "quantisation {e:?}: max error {:.2e} of RMS q", err);
        }
        let (max, rms, relative) = self.basis_f16;
        let _ = writeln!(s, "basis in f16: position error max {max:.2e} m, RMS {rms:.2e} m ({:.3}% of the RMS motion)", 100.0 * relative);
        if self.from_rest.is_empty() {
            let _ = writeln!(s, "from rest: not recorded ([sampling] from_rest = false): only walks' first hits start from rest");
        } else {
            let pairs: Vec<String> = self.from_rest.iter().map(|(e, k)| format!("{e} at rest under {k}")).collect();
            let _ = writeln!(s, "from rest: {} (excitation, force) pairs covered: {}", pairs.len(), pairs.join(", "));
        }
        for c in &self.tuning.coverage {
            let _ = writeln!(
                s,
                "coverage {} in {} ({} hits of the tuning scripts): state at the hit to the nearest IRF start, mean {:.3}, max {:.3} (of RMS start)",
                c.excitation,
                c.regime.name(),
                c.hits,
                c.mean,
                c.max
            );
        }
        if let Some(t) = &self.transfer {
            let _ = writeln!(s, "{}", t.line());
        }
        let sections: Vec<String> = self.sections.iter().map(|(t, b)| format!("{t} {b}")).collect();
        let _ = writeln!(s, "portrait: {} bytes ({})", self.portrait_bytes, sections.join(", "));
        s
    }
}
