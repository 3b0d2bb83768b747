//! Pictures of one script, simulation against playback, front view (x right, z up): a
//! strip of moments (SVG) and the whole script in real time (GIF).

use glam::DVec3;

use super::playback::played_frames;
use super::truth::Truth;
use crate::error::{Error, Result};

/// Front-view box (x right, z up) around every simulated position of `frames`.
fn front_extent(frames: &[&Vec<DVec3>]) -> (DVec3, f64) {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in frames.iter().flat_map(|f| f.iter()) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    (lo, (hi.x - lo.x).max(hi.z - lo.z).max(1e-9))
}

/// A strip of `panels` moments of one script, front view (x right, z up): the simulation
/// in blue and the playback in orange, drawn over each other, so a person can see where
/// they part.
pub fn preview_svg(truth: &Truth, portrait_bytes: &[u8], script: usize, panels: usize) -> Result<String> {
    let played = played_frames(portrait_bytes, &truth.scripts[script], truth.frame_dt_s as f32)?;
    let frames = &truth.frames[script];
    let n = truth.render_rest.len();
    let picks: Vec<usize> = (0..panels).map(|k| (k * (frames.len() - 1)) / panels.max(2).saturating_sub(1).max(1)).collect();
    // One scale for every panel, from the extent of all shown positions.
    let (lo, extent) = front_extent(&picks.iter().map(|&f| &frames[f]).collect::<Vec<_>>());
    let size = 180.0;
    let (w, h) = (size * panels as f64 + 10.0, size + 40.0);
    let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' fill='white'/>\n");
    for (k, &f) in picks.iter().enumerate() {
        let play = &played[f].xyz;
        let ox = 5.0 + k as f64 * size;
        let map = |x: f64, z: f64| (ox + 10.0 + (size - 20.0) * (x - lo.x) / extent, 10.0 + (size - 20.0) * (1.0 - (z - lo.z) / extent));
        svg += &format!("<rect x='{ox}' y='5' width='{}' height='{}' fill='none' stroke='#ccc'/>\n", size - 4.0, size);
        for p in &frames[f] {
            let (x, y) = map(p.x, p.z);
            svg += &format!("<circle cx='{x:.1}' cy='{y:.1}' r='1.6' fill='#1f77b4' fill-opacity='0.6'/>");
        }
        for v in 0..n {
            let (x, y) = map(play[3 * v] as f64, play[3 * v + 2] as f64);
            svg += &format!("<circle cx='{x:.1}' cy='{y:.1}' r='1.0' fill='#ff7f0e' fill-opacity='0.8'/>");
        }
        svg += &format!("\n<text x='{}' y='{}' text-anchor='middle'>t = {:.2} s</text>\n", ox + size / 2.0, size + 22.0, f as f64 * truth.frame_dt_s);
    }
    svg += &format!("<text x='10' y='{}' fill='#1f77b4'>simulation</text><text x='90' y='{}' fill='#ff7f0e'>playback</text>\n", h - 4.0, h - 4.0);
    Ok(svg + "</svg>\n")
}

/// An animated GIF of one script in real time, front view: the simulation (blue, left)
/// beside the playback (orange, right, over the simulation in grey), with a bar under
/// each frame marking time and the hits.
pub fn preview_gif(truth: &Truth, portrait_bytes: &[u8], script: usize) -> Result<Vec<u8>> {
    const SIZE: usize = 220;
    // Palette indices.
    const WHITE: u8 = 0;
    const GREY: u8 = 1;
    const BLUE: u8 = 2;
    const ORANGE: u8 = 3;
    const BLACK: u8 = 4;
    let palette = [255, 255, 255, 200, 200, 200, 31, 119, 180, 255, 127, 14, 60, 60, 60];
    let played = played_frames(portrait_bytes, &truth.scripts[script], truth.frame_dt_s as f32)?;
    let frames = &truth.frames[script];
    let hits: Vec<usize> = truth.scripts[script].hits.iter().map(|&(f, _)| f).collect();
    let (lo, extent) = front_extent(&frames.iter().collect::<Vec<_>>());
    let (w, h) = (2 * SIZE + 30, SIZE + 30);
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, w as u16, h as u16, &palette).map_err(|e| Error::Mismatch(format!("preview.gif: {e}")))?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| Error::Mismatch(format!("preview.gif: {e}")))?;
        let delay = ((truth.frame_dt_s * 100.0).round() as u16).max(2);
        for (f, (sim, play)) in frames.iter().zip(played.iter().map(|p| &p.xyz)).enumerate() {
            let mut pixels = vec![WHITE; w * h];
            let mut dot = |ox: usize, x: f64, z: f64, color: u8| {
                let px = ox as f64 + 5.0 + (SIZE as f64 - 10.0) * (x - lo.x) / extent;
                let py = 5.0 + (SIZE as f64 - 10.0) * (1.0 - (z - lo.z) / extent);
                let (cx, cy) = (px.round() as i64, py.round() as i64);
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (x, y) = (cx + dx, cy + dy);
                    if (0..w as i64).contains(&x) && (0..h as i64).contains(&y) {
                        pixels[y as usize * w + x as usize] = color;
                    }
                }
            };
            let right = SIZE + 20;
            for p in sim {
                dot(10, p.x, p.z, BLUE);
                dot(right, p.x, p.z, GREY);
            }
            for xyz in play.chunks_exact(3) {
                dot(right, xyz[0] as f64, xyz[2] as f64, ORANGE);
            }
            // Time bar: elapsed in black, hits as orange ticks.
            let bar_y = h - 12;
            let at = |frame: usize| 10 + (w - 20) * frame / frames.len().max(1);
            for x in 10..at(f + 1) {
                pixels[bar_y * w + x] = BLACK;
                pixels[(bar_y + 1) * w + x] = BLACK;
            }
            for &hit in &hits {
                for y in bar_y - 3..bar_y + 5 {
                    pixels[y * w + at(hit).min(w - 1)] = ORANGE;
                }
            }
            let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, pixels, None);
            frame.delay = delay;
            encoder.write_frame(&frame).map_err(|e| Error::Mismatch(format!("preview.gif: {e}")))?;
        }
    }
    Ok(out)
}
