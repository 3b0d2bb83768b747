//! Scoring a portrait against the truth: relative mass-weighted RMS error per script,
//! next to the one-frame-late yardstick, the largest pop, and the run time of each part.

use std::time::Instant;

use glam::DVec3;
use quaver::{Blend, Portrait};

use super::normals::NormalsRow;
use super::playback::play_timing_hits;
use super::script::Regime;
use super::truth::Truth;
use crate::error::{Error, Result};

/// Per-script results.
#[derive(Clone, Debug)]
pub struct ScriptResult {
    pub regime: Regime,
    pub index: usize,
    /// Playback against the simulation: √(Σ‖Δp‖²_M / Σ‖p_sim − p_rest‖²_M).
    pub relative_error: f64,
    /// The same in metres: √(Σ‖Δp‖²_M / (frames · total mass)).
    pub rms_error_m: f64,
    /// The simulation against itself with every hit one frame (≥ 1/60 s) late.
    pub yardstick: f64,
    /// Largest frame-to-frame vertex jump of playback over that of the simulation.
    pub pop_ratio: f64,
    /// Mass-weighted RMS playback error of each frame, metres (for the plot).
    pub error_over_time: Vec<f64>,
    /// Mass-weighted RMS displacement of the simulation from rest at each frame, metres.
    pub displacement_over_time: Vec<f64>,
}

/// Timings measured in the same run.
#[derive(Clone, Debug, Default)]
pub struct Timings {
    /// Timed frame by frame between the error sums (the basis out of L1, as in a game
    /// that does other work between frames).
    pub player_ns_per_frame: f64,
    pub reconstruction_ns_per_frame: f64,
    /// The same frames played again back to back, doing nothing else: the caches warm.
    pub hot_player_ns_per_frame: f64,
    pub hot_reconstruction_ns_per_frame: f64,
    pub simulator_ms_per_frame: f64,
}

pub struct Evaluation {
    pub results: Vec<ScriptResult>,
    pub timings: Timings,
    pub frame_dt_s: f64,
    pub vertices: usize,
    pub r: usize,
    /// The normals study, when the caller ran one (`normals::normals_study`).
    pub normals: Option<Vec<NormalsRow>>,
}

impl Evaluation {
    /// Mean relative error over all scripts.
    pub fn mean_error(&self) -> f64 {
        self.results.iter().map(|r| r.relative_error).sum::<f64>() / self.results.len().max(1) as f64
    }

    /// Mean relative error over the scripts of one regime (NaN when it has none).
    pub fn regime_error(&self, regime: Regime) -> f64 {
        let errors: Vec<f64> = self.results.iter().filter(|r| r.regime == regime).map(|r| r.relative_error).collect();
        errors.iter().sum::<f64>() / errors.len() as f64
    }
}

fn vec3(xyz: &[f32]) -> DVec3 {
    DVec3::new(xyz[0] as f64, xyz[1] as f64, xyz[2] as f64)
}

/// Plays every script of `truth` through the portrait and compares, frame by frame.
pub fn score(truth: &Truth, portrait_bytes: &[u8]) -> Result<Evaluation> {
    score_with(truth, portrait_bytes, Some(Blend::Matched))
}

/// `score`, playing hits with a strength by `blend` (see `play_timing_hits`).
pub fn score_with(truth: &Truth, portrait_bytes: &[u8], blend: Option<Blend>) -> Result<Evaluation> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let n = truth.render_rest.len();
    if n != portrait.meta().vertex_count as usize {
        return Err(Error::Mismatch(format!("portrait has {} vertices, the scene {n}: not this scene's portrait", portrait.meta().vertex_count)));
    }
    let total_mass = truth.total_mass();
    let mut results = Vec::new();
    let (mut player_s, mut recon_s, mut frames_total) = (0.0, 0.0, 0usize);
    for (index, (script, frames)) in truth.scripts.iter().zip(&truth.frames).enumerate() {
        let mut xyz = vec![0.0f32; 3 * n];
        let mut previous = vec![0.0f32; 3 * n];
        let (mut err2, mut disp2, mut jump_play) = (0.0, 0.0, 0.0f64);
        let mut over_time = Vec::with_capacity(frames.len());
        let mut displacement = Vec::with_capacity(frames.len());
        player_s += play_timing_hits(portrait, script, truth.frame_dt_s as f32, blend, &mut Vec::new(), |f, player| {
            let t = Instant::now();
            player.positions(0, n as u32, &mut xyz).map_err(|s| Error::player("positions", s))?;
            recon_s += t.elapsed().as_secs_f64();
            let sim_frame = &frames[f];
            let (mut fe, mut fd) = (0.0, 0.0);
            for v in 0..n {
                let p = vec3(&xyz[3 * v..]);
                fe += truth.weights[v] * (p - sim_frame[v]).length_squared();
                fd += truth.weights[v] * (sim_frame[v] - truth.render_rest[v]).length_squared();
                if f > 0 {
                    jump_play = jump_play.max((p - vec3(&previous[3 * v..])).length());
                }
            }
            err2 += fe;
            disp2 += fd;
            over_time.push((fe / total_mass).sqrt());
            displacement.push((fd / total_mass).sqrt());
            previous.copy_from_slice(&xyz);
            Ok(())
        })?;
        frames_total += frames.len();
        results.push(ScriptResult {
            regime: script.regime,
            index,
            relative_error: (err2 / disp2.max(1e-300)).sqrt(),
            rms_error_m: (err2 / (frames.len() as f64 * total_mass)).sqrt(),
            yardstick: truth.yardstick[index],
            pop_ratio: jump_play / truth.jump_sim[index].max(1e-300),
            error_over_time: over_time,
            displacement_over_time: displacement,
        });
    }
    // Every script again, back to back, doing nothing but play.
    let (mut hot_player_s, mut hot_recon_s) = (0.0, 0.0);
    let mut xyz = vec![0.0f32; 3 * n];
    for script in &truth.scripts {
        hot_player_s += play_timing_hits(portrait, script, truth.frame_dt_s as f32, blend, &mut Vec::new(), |_, player| {
            let t = Instant::now();
            player.positions(0, n as u32, &mut xyz).map_err(|s| Error::player("positions", s))?;
            hot_recon_s += t.elapsed().as_secs_f64();
            Ok(())
        })?;
    }
    let per_frame = |s: f64| 1e9 * s / frames_total.max(1) as f64;
    let timings = Timings {
        player_ns_per_frame: per_frame(player_s),
        reconstruction_ns_per_frame: per_frame(recon_s),
        hot_player_ns_per_frame: per_frame(hot_player_s),
        hot_reconstruction_ns_per_frame: per_frame(hot_recon_s),
        simulator_ms_per_frame: truth.simulator_ms_per_frame,
    };
    Ok(Evaluation { results, timings, frame_dt_s: truth.frame_dt_s, vertices: n, r: portrait.reduced_dim(), normals: None })
}

pub(crate) fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(|a, b| a.total_cmp(b));
    let i = ((values.len() as f64 - 1.0) * p).round() as usize;
    values.get(i).copied().unwrap_or(f64::NAN)
}
