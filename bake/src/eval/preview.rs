//! Pictures of one script, simulation against playback, as the shaded render mesh in a
//! three-quarter view with the portrait's up axis upwards: a strip of moments (an SVG
//! around a PNG) and the whole script in real time (GIF).

use glam::DVec3;
use quaver::Portrait;

use super::playback::played_frames;
use super::truth::Truth;
use crate::error::{Error, Result};
use crate::raster::{self, Canvas, Mesh, View};

/// What every picture of a portrait needs: its triangles (those of `TRIS`; none draws
/// each vertex as a dot) and its up axis.
pub struct Look {
    pub triangles: Vec<[u32; 3]>,
    pub up: DVec3,
}

impl Look {
    pub fn of(portrait_bytes: &[u8]) -> Result<Look> {
        let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
        let triangles = portrait.triangles().map(|t| t.indices().chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()).unwrap_or_default();
        Ok(Look { triangles, up: DVec3::from(portrait.meta().up.vector().map(f64::from)) })
    }

    /// Draws `positions` into the square at (`x0`, `y0`).
    pub fn draw(&self, canvas: &mut Canvas, view: &View, x0: usize, y0: usize, size: usize, mesh: (&[DVec3], usize, Option<&[f32]>, f64)) {
        let (positions, ramp, tint, lit) = mesh;
        if self.triangles.is_empty() {
            // A tiny triangle per vertex: a dot, depth-tested like the rest.
            let dots: Vec<DVec3> = positions.iter().flat_map(|&p| [p, p + view_offset(view, 0), p + view_offset(view, 1)]).collect();
            let triangles: Vec<[u32; 3]> = (0..positions.len() as u32).map(|v| [3 * v, 3 * v + 1, 3 * v + 2]).collect();
            let tints: Option<Vec<f32>> = tint.map(|t| t.iter().flat_map(|&a| [a; 3]).collect());
            canvas.mesh(view, x0, y0, size, &Mesh { positions: &dots, triangles: &triangles, ramp, tint: tints.as_deref(), lit: 0.0 });
        } else {
            canvas.mesh(view, x0, y0, size, &Mesh { positions, triangles: &self.triangles, ramp, tint, lit });
        }
    }
}

/// A world-space offset of about three pixels along screen axis `axis`.
fn view_offset(view: &View, axis: usize) -> DVec3 {
    view.pixel_axis(axis) * 3.0
}

/// A strip of `panels` moments of one script: the simulation (blue) above the playback
/// (orange), each moment at one scale, so a person can see where they part.
pub fn preview_svg(truth: &Truth, portrait_bytes: &[u8], script: usize, panels: usize) -> Result<String> {
    const SIZE: usize = 180;
    let look = Look::of(portrait_bytes)?;
    let played = played_frames(portrait_bytes, &truth.scripts[script], truth.frame_dt_s as f32)?;
    let frames = &truth.frames[script];
    let picks: Vec<usize> = (0..panels).map(|k| (k * (frames.len() - 1)) / panels.max(2).saturating_sub(1).max(1)).collect();
    let played: Vec<Vec<DVec3>> =
        picks.iter().map(|&f| played[f].xyz.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect()).collect();
    let view = View::fit(picks.iter().flat_map(|&f| &frames[f]).chain(played.iter().flatten()), look.up, SIZE as f64);
    let (w, h) = (SIZE * panels, 2 * SIZE + 24);
    let mut canvas = Canvas::new(w, h);
    let mut labels = Vec::new();
    for (k, &f) in picks.iter().enumerate() {
        look.draw(&mut canvas, &view, k * SIZE, 0, SIZE, (&frames[f], raster::SIMULATION, None, 1.0));
        look.draw(&mut canvas, &view, k * SIZE, SIZE, SIZE, (&played[k], raster::PLAYBACK, None, 1.0));
        labels.push(((k * SIZE + SIZE / 2) as f64, (2 * SIZE + 16) as f64, format!("t = {:.2} s", f as f64 * truth.frame_dt_s)));
    }
    labels.push((40.0, 14.0, "simulation".into()));
    labels.push((40.0, (SIZE + 14) as f64, "playback".into()));
    let png = canvas.png(&raster::palette([255, 255, 255])).map_err(|e| Error::Mismatch(format!("preview.svg: {e}")))?;
    Ok(raster::labelled_svg(&png, w, h, &labels))
}

/// An animated GIF of one script in real time: the simulation (blue, left) beside the
/// playback (orange, right), with a bar under each frame marking time and the hits.
pub fn preview_gif(truth: &Truth, portrait_bytes: &[u8], script: usize) -> Result<Vec<u8>> {
    const SIZE: usize = 220;
    let look = Look::of(portrait_bytes)?;
    let played = played_frames(portrait_bytes, &truth.scripts[script], truth.frame_dt_s as f32)?;
    let frames = &truth.frames[script];
    let hits: Vec<usize> = truth.scripts[script].hits.iter().map(|&(f, _)| f).collect();
    let view = View::fit(frames.iter().flatten(), look.up, SIZE as f64);
    let (w, h) = (2 * SIZE + 10, SIZE + 20);
    let palette = raster::palette([255, 255, 255]);
    let fail = |e: gif::EncodingError| Error::Mismatch(format!("preview.gif: {e}"));
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, w as u16, h as u16, &palette).map_err(fail)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
        let delay = ((truth.frame_dt_s * 100.0).round() as u16).max(2);
        for (f, (sim, play)) in frames.iter().zip(played.iter().map(|p| &p.xyz)).enumerate() {
            let mut canvas = Canvas::new(w, h);
            let play: Vec<DVec3> = play.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
            look.draw(&mut canvas, &view, 0, 0, SIZE, (sim, raster::SIMULATION, None, 1.0));
            look.draw(&mut canvas, &view, SIZE + 10, 0, SIZE, (&play, raster::PLAYBACK, None, 1.0));
            time_bar(&mut canvas, f, frames.len(), &hits);
            let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, canvas.pixels, None);
            frame.delay = delay;
            encoder.write_frame(&frame).map_err(fail)?;
        }
    }
    Ok(out)
}

/// Under the picture: time elapsed at frame `f` of `frames` in ink, each hit a tick.
pub fn time_bar(canvas: &mut Canvas, f: usize, frames: usize, hits: &[usize]) {
    let (w, y) = (canvas.width, canvas.height as i64 - 10);
    let at = |frame: usize| (10 + (w - 20) * frame / frames.max(1)) as i64;
    for x in 10..at(f + 1) {
        canvas.set(x, y, raster::INK);
        canvas.set(x, y + 1, raster::INK);
    }
    for &hit in hits {
        for dy in -3..5 {
            canvas.set(at(hit), y + dy, raster::shade(raster::PLAYBACK, 0.5));
        }
    }
}
