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
use super::script::Regime;
use super::truth::Truth;
use crate::error::{Error, Result};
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
    let svg = worst.map(|s| shaded_svg(&truth.frames[s.script][s.frame], &s.truth, &s.played, ch, s.frame as f64 * truth.frame_dt_s)).unwrap_or_default();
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

/// Three front views (x right, z up) of the simulated mesh, each vertex a dot: shaded by
/// AO (black 0, white 1) ray-cast on the left, the player's AO in the middle, and their
/// difference on the right (white 0, red 0.05 or more).
fn shaded_svg(positions: &[DVec3], truth: &[f32], played: &[f32], ch: usize, t_s: f64) -> String {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    positions.iter().for_each(|p| {
        lo = lo.min(*p);
        hi = hi.max(*p);
    });
    let extent = (hi.x - lo.x).max(hi.z - lo.z).max(1e-9);
    let size = 260.0;
    let mut svg = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='#7fa7c9'/>\n",
        3.0 * size + 30.0,
        size + 40.0
    );
    let difference: Vec<f32> = truth.iter().zip(played).map(|(a, b)| (a - b).abs()).collect();
    // Back to front along y, so nearer dots cover farther ones.
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by(|&a, &b| positions[b].y.total_cmp(&positions[a].y));
    let panels = [(truth, "ray-cast truth (AO)"), (played, "playback (XFER)"), (&difference[..], "|difference|, red = 0.05")];
    for (panel, (values, label)) in panels.into_iter().enumerate() {
        let ox = 10.0 + panel as f64 * (size + 10.0);
        for &v in &order {
            let p = positions[v];
            let (x, y) = (ox + 10.0 + (size - 20.0) * (p.x - lo.x) / extent, 10.0 + (size - 20.0) * (1.0 - (p.z - lo.z) / extent));
            let fill = if panel < 2 {
                let g = (255.0 * values[v * ch].clamp(0.0, 1.0)).round() as u8;
                format!("rgb({g},{g},{g})")
            } else {
                let e = (255.0 * (1.0 - values[v * ch] / 0.05).clamp(0.0, 1.0)).round() as u8;
                format!("rgb(255,{e},{e})")
            };
            svg += &format!("<circle cx='{x:.1}' cy='{y:.1}' r='3' fill='{fill}'/>");
        }
        svg += &format!("\n<text x='{}' y='{}' text-anchor='middle'>{label}, t = {t_s:.2} s</text>\n", ox + size / 2.0, size + 28.0);
    }
    svg + "</svg>\n"
}

/// An animated GIF of script `script` (every other frame, in real time), front view
/// (x right, z up) of the simulated mesh, each vertex a 3-pixel dot shaded by AO: rays
/// cast on the simulated mesh on the left, the player's AO on the right.
pub fn transfer_gif(scene: &Scene, truth: &Truth, triangles: &[[u32; 3]], portrait_bytes: &[u8], script: usize) -> Result<Vec<u8>> {
    const SIZE: usize = 220;
    const LEVELS: usize = 32;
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
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    frames.iter().flatten().for_each(|p| {
        lo = lo.min(*p);
        hi = hi.max(*p);
    });
    let extent = (hi.x - lo.x).max(hi.z - lo.z).max(1e-9);
    // Palette: LEVELS greys (index = level), then the background.
    let background = LEVELS as u8;
    let mut palette: Vec<u8> = (0..LEVELS).flat_map(|g| [(255 * g / (LEVELS - 1)) as u8; 3]).collect();
    palette.extend([127, 167, 201]);
    let (w, h) = (2 * SIZE + 30, SIZE + 10);
    let mut out = Vec::new();
    {
        let fail = |e: gif::EncodingError| Error::Mismatch(format!("transfer.gif: {e}"));
        let mut encoder = gif::Encoder::new(&mut out, w as u16, h as u16, &palette).map_err(fail)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
        let delay = ((2.0 * truth.frame_dt_s * 100.0).round() as u16).max(2);
        let mut order: Vec<usize> = (0..n as usize).collect();
        for ((f, ao), truth_ao) in played.iter().zip(&cast) {
            let mut pixels = vec![background; w * h];
            order.sort_by(|&a, &b| frames[*f][b].y.total_cmp(&frames[*f][a].y));
            for (ox, values) in [(10usize, truth_ao), (SIZE + 20, ao)] {
                for &v in &order {
                    let p = frames[*f][v];
                    let px = ox as f64 + 5.0 + (SIZE as f64 - 10.0) * (p.x - lo.x) / extent;
                    let py = 5.0 + (SIZE as f64 - 10.0) * (1.0 - (p.z - lo.z) / extent);
                    let level = (values[v].clamp(0.0, 1.0) * (LEVELS - 1) as f32).round() as u8;
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let (x, y) = (px.round() as i64 + dx, py.round() as i64 + dy);
                            if (0..w as i64).contains(&x) && (0..h as i64).contains(&y) {
                                pixels[y as usize * w + x as usize] = level;
                            }
                        }
                    }
                }
            }
            let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, pixels, None);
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
