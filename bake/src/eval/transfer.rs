//! Radiance transfer against ray-cast truth: each held-out script played back, and at
//! every few frames the player's AO and bent normals next to rays cast against the
//! simulated mesh of that frame (the truth) and against the played-back mesh (which
//! separates the map from q from the trajectory's own error).

use std::time::Instant;

use glam::DVec3;
use quaver::transfer::Channels;
use quaver::Portrait;
use rayon::prelude::*;

use super::playback::play;
use super::preview::{time_bar, Look};
use super::script::Regime;
use super::truth::Truth;
use crate::error::{Error, Result};
use crate::raster::{self, Canvas, View};
use crate::scene::Scene;
use crate::transfer::{transfer_at, Rays};

/// One regime's transfer errors over the frames scored.
#[derive(Clone, Debug)]
pub struct TransferRow {
    pub regime: Regime,
    pub frames: usize,
    /// |AO played − AO ray-cast on the simulated mesh| per vertex and frame: mean, p95.
    pub ao_mean: f64,
    pub ao_p95: f64,
    /// |AO played − AO ray-cast on the played mesh|: the map's part of the error.
    pub ao_fit_mean: f64,
    /// Bent normal, played against truth: mean angle (degrees); NaN without bent normals.
    pub bent_deg: f64,
    /// What a static (rest) AO would get wrong: mean |AO at rest − truth|.
    pub static_ao_mean: f64,
}

/// The study: a row per regime, the bytes, the cost per frame, and a picture.
pub struct TransferStudy {
    pub rows: Vec<TransferRow>,
    pub rays: usize,
    pub rank: u32,
    pub channels: u32,
    pub section_bytes: usize,
    /// Per call on the whole mesh, ns: AO alone, every channel, positions.
    pub ns_ao: f64,
    pub ns_all: f64,
    pub ns_positions: f64,
    /// Front views, AO-shaded: ray-cast truth beside playback and their difference, at
    /// the scored frame where the truth's AO is furthest from rest.
    pub svg: String,
}

/// One scored frame: (script, frame, truth cast, played transfer, played-mesh cast).
struct Scored {
    script: usize,
    frame: usize,
    truth: Vec<f32>,
    played: Vec<f32>,
    played_cast: Vec<f32>,
}

/// Scores every `every`-th frame of each script of `truth`; `None` when the portrait
/// stores no transfer.
pub fn transfer_study(scene: &Scene, truth: &Truth, triangles: &[[u32; 3]], portrait_bytes: &[u8], every: usize) -> Result<Option<TransferStudy>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let Some(t) = portrait.transfer() else { return Ok(None) };
    let ch = t.channels as usize;
    let n = portrait.meta().vertex_count;
    let rays = Rays { count: scene.transfer.rays, bent_normal: ch == 4 };
    let obstacles = scene.obstacle_shapes();
    let mut picked: Vec<(usize, usize, Vec<f32>, Vec<f32>)> = Vec::new(); // script, frame, played xyz, played transfer
    for (s, script) in truth.scripts.iter().enumerate() {
        play(portrait, script, truth.frame_dt_s as f32, |f, player| {
            if f % every.max(1) == every.max(1) - 1 {
                let mut xyz = vec![0.0f32; 3 * n as usize];
                let mut out = vec![0.0f32; ch * n as usize];
                player.positions(0, n, &mut xyz).map_err(|e| Error::player("positions", e))?;
                player.transfer(0, n, Channels::All, &mut out).map_err(|e| Error::player("transfer", e))?;
                picked.push((s, f, xyz, out));
            }
            Ok(())
        })?;
    }
    let f32s = |p: &[DVec3]| -> Vec<f32> { p.iter().flat_map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect() };
    let scored: Vec<Scored> = picked
        .into_par_iter()
        .map(|(script, frame, xyz, played)| Scored {
            script,
            frame,
            truth: transfer_at(&f32s(&truth.frames[script][frame]), triangles, &obstacles, rays),
            played_cast: transfer_at(&xyz, triangles, &obstacles, rays),
            played,
        })
        .collect();
    let rest: Vec<f32> = (0..n as usize).flat_map(|v| (0..ch).map(move |k| (v, k))).map(|(v, k)| t.rest[k * n as usize + v]).collect();
    let mut rows = Vec::new();
    for regime in Regime::ALL {
        let mine: Vec<&Scored> = scored.iter().filter(|s| truth.scripts[s.script].regime == regime).collect();
        if mine.is_empty() {
            continue;
        }
        let ao = |a: &[f32], b: &[f32]| -> Vec<f64> { a.iter().step_by(ch).zip(b.iter().step_by(ch)).map(|(x, y)| (x - y).abs() as f64).collect() };
        let mut errors: Vec<f64> = mine.iter().flat_map(|s| ao(&s.played, &s.truth)).collect();
        errors.sort_by(f64::total_cmp);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let fit: Vec<f64> = mine.iter().flat_map(|s| ao(&s.played, &s.played_cast)).collect();
        let still: Vec<f64> = mine.iter().flat_map(|s| ao(&rest, &s.truth)).collect();
        let bent_deg = if ch == 4 {
            let angles: Vec<f64> = mine
                .iter()
                .flat_map(|s| s.played.chunks_exact(4).zip(s.truth.chunks_exact(4)))
                .filter(|(a, b)| a[1..].iter().any(|x| *x != 0.0) && b[1..].iter().any(|x| *x != 0.0))
                .map(|(a, b)| (a[1] * b[1] + a[2] * b[2] + a[3] * b[3]).clamp(-1.0, 1.0).acos().to_degrees() as f64)
                .collect();
            mean(&angles)
        } else {
            f64::NAN
        };
        rows.push(TransferRow {
            regime,
            frames: mine.len(),
            ao_mean: mean(&errors),
            ao_p95: errors.get(errors.len() * 95 / 100).copied().unwrap_or(f64::NAN),
            ao_fit_mean: mean(&fit),
            bent_deg,
            static_ao_mean: mean(&still),
        });
    }
    // Cost per call on the whole mesh, next to positions, in one run.
    let mut buffer = vec![0.0; quaver::Player::buffer_len(&portrait)];
    let mut player = quaver::Player::new(portrait, &mut buffer).map_err(|s| Error::player("player", s))?;
    player.excite(0).and_then(|_| player.advance(0.05)).map_err(|s| Error::player("player", s))?;
    let mut out = vec![0.0f32; ch.max(3) * n as usize];
    let mut time = |f: &mut dyn FnMut(&mut [f32])| {
        let reps = 2000;
        let start = Instant::now();
        for _ in 0..reps {
            f(&mut out);
        }
        start.elapsed().as_secs_f64() * 1e9 / reps as f64
    };
    let ns_ao = time(&mut |o| {
        let _ = std::hint::black_box(player.transfer(0, n, Channels::AmbientOcclusion, o));
    });
    let ns_all = time(&mut |o| {
        let _ = std::hint::black_box(player.transfer(0, n, Channels::All, o));
    });
    let ns_positions = time(&mut |o| {
        let _ = std::hint::black_box(player.positions(0, n, o));
    });
    let worst = scored.iter().max_by(|a, b| {
        let change = |s: &Scored| s.truth.iter().step_by(ch).zip(rest.iter().step_by(ch)).map(|(x, y)| (x - y).abs()).sum::<f32>();
        change(a).total_cmp(&change(b))
    });
    let look = Look::of(portrait_bytes)?;
    let svg = match worst {
        Some(s) => shaded_svg(&look, &truth.frames[s.script][s.frame], &s.truth, &s.played, ch, s.frame as f64 * truth.frame_dt_s)?,
        None => String::new(),
    };
    Ok(Some(TransferStudy {
        rows,
        rays: rays.count,
        rank: t.rank,
        channels: t.channels,
        section_bytes: portrait.section(quaver::sections::transfer::TAG).map_or(0, |b| b.len()),
        ns_ao,
        ns_all,
        ns_positions,
        svg,
    }))
}

/// Three views of the simulated mesh, shaded by AO (black 0, white 1) over a little
/// light: ray-cast on the left, the player's AO in the middle, and their difference on
/// the right (white 0, red 0.05 or more).
fn shaded_svg(look: &Look, positions: &[DVec3], truth: &[f32], played: &[f32], ch: usize, t_s: f64) -> Result<String> {
    const SIZE: usize = 260;
    let view = View::fit(positions, look.up, SIZE as f64);
    let pick = |values: &[f32]| values.iter().step_by(ch).copied().collect::<Vec<f32>>();
    let (truth, played) = (pick(truth), pick(played));
    let difference: Vec<f32> = truth.iter().zip(&played).map(|(a, b)| (a - b).abs() / 0.05).collect();
    let (w, h) = (3 * SIZE, SIZE + 24);
    let mut canvas = Canvas::new(w, h);
    let panels = [
        (&truth, raster::GREY, 0.3, "ray-cast truth (AO)"),
        (&played, raster::GREY, 0.3, "playback (XFER)"),
        (&difference, raster::ERROR, 0.0, "|difference|, red = 0.05"),
    ];
    let mut labels = Vec::new();
    for (k, (values, ramp, lit, label)) in panels.into_iter().enumerate() {
        look.draw(&mut canvas, &view, k * SIZE, 0, SIZE, (positions, ramp, Some(values), lit));
        labels.push(((k * SIZE + SIZE / 2) as f64, (SIZE + 16) as f64, format!("{label}, t = {t_s:.2} s")));
    }
    let png = canvas.png(&raster::palette([127, 167, 201])).map_err(|e| Error::Mismatch(format!("transfer.svg: {e}")))?;
    Ok(raster::labelled_svg(&png, w, h, &labels))
}

/// An animated GIF of script `script` (every other frame, in real time): the simulated
/// mesh shaded by AO, rays cast on it on the left, the player's AO on the right.
pub fn transfer_gif(scene: &Scene, truth: &Truth, triangles: &[[u32; 3]], portrait_bytes: &[u8], script: usize) -> Result<Vec<u8>> {
    const SIZE: usize = 220;
    let look = Look::of(portrait_bytes)?;
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let n = portrait.meta().vertex_count;
    let mut played: Vec<(usize, Vec<f32>)> = Vec::new();
    play(portrait, &truth.scripts[script], truth.frame_dt_s as f32, |f, player| {
        if f % 2 == 0 {
            let mut ao = vec![0.0f32; n as usize];
            player.transfer(0, n, Channels::AmbientOcclusion, &mut ao).map_err(|e| Error::player("transfer", e))?;
            played.push((f, ao));
        }
        Ok(())
    })?;
    let frames = &truth.frames[script];
    let rays = Rays { count: scene.transfer.rays, bent_normal: false };
    let obstacles = scene.obstacle_shapes();
    let cast: Vec<Vec<f32>> = played
        .par_iter()
        .map(|(f, _)| transfer_at(&frames[*f].iter().flat_map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect::<Vec<_>>(), triangles, &obstacles, rays))
        .collect();
    let hits: Vec<usize> = truth.scripts[script].hits.iter().map(|&(f, _)| f).collect();
    let view = View::fit(frames.iter().flatten(), look.up, SIZE as f64);
    let (w, h) = (2 * SIZE + 10, SIZE + 20);
    let palette = raster::palette([127, 167, 201]);
    let mut out = Vec::new();
    {
        let fail = |e: gif::EncodingError| Error::Mismatch(format!("transfer.gif: {e}"));
        let mut encoder = gif::Encoder::new(&mut out, w as u16, h as u16, &palette).map_err(fail)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
        let delay = ((2.0 * truth.frame_dt_s * 100.0).round() as u16).max(2);
        for ((f, ao), truth_ao) in played.iter().zip(&cast) {
            let mut canvas = Canvas::new(w, h);
            look.draw(&mut canvas, &view, 0, 0, SIZE, (&frames[*f], raster::GREY, Some(truth_ao), 0.3));
            look.draw(&mut canvas, &view, SIZE + 10, 0, SIZE, (&frames[*f], raster::GREY, Some(ao), 0.3));
            time_bar(&mut canvas, *f, frames.len(), &hits);
            let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, canvas.pixels, None);
            frame.delay = delay;
            encoder.write_frame(&frame).map_err(fail)?;
        }
    }
    Ok(out)
}

impl TransferStudy {
    /// The table, bytes and cost.
    pub fn markdown(&self) -> String {
        let mut s = String::from("| regime | frames | AO error mean | AO error p95 | of which the map (vs rays on the played mesh) | bent normal (deg) | static AO error |\n|---|---|---|---|---|---|---|\n");
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {:.4} | {:.4} | {:.4} | {:.1} | {:.4} |\n",
                r.regime.name(),
                r.frames,
                r.ao_mean,
                r.ao_p95,
                r.ao_fit_mean,
                r.bent_deg,
                r.static_ao_mean
            );
        }
        s += &format!(
            "\nAO in [0, 1], {} rays per vertex for truth and bake; XFER {} bytes ({} channel{}, r_t = {}); per call on the whole mesh: AO {:.0} ns, every channel {:.0} ns, positions {:.0} ns (AO / positions = {:.2}).\n",
            self.rays,
            self.section_bytes,
            self.channels,
            if self.channels == 1 { "" } else { "s" },
            self.rank,
            self.ns_ao,
            self.ns_all,
            self.ns_positions,
            self.ns_ao / self.ns_positions.max(1e-9)
        );
        s
    }
}
