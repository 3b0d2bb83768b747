//! `quaver view --record SCRIPT --out DIR`: a scripted set of hits played through the
//! page in a headless Chromium, one PNG per frame (for docs and bug reports).
//!
//! The script is `quaver_bake::hits::HitScript` (its mixes are played as the first
//! excitation).

use std::path::Path;
use std::time::Duration;

use serde_json::{json, Value};

use quaver_bake::error::{self, Error};
use quaver_bake::hits::{Call, HitScript};

use super::chrome::Chrome;
use super::{Options, Server};

/// What a recording wrote and measured.
pub struct Recording {
    pub frames: usize,
    /// The canvas at half size, every frame, as `DIR/record.gif`.
    pub gif_bytes: usize,
    /// The page's draw (GPU reconstruction and shading, waited for), ms per frame.
    pub draw_ms: f64,
}

/// Records `script_path` played on `portrait` into `out/frame-NNNN.png`.
pub fn record(portrait: &Path, scene: Option<&Path>, script_path: &Path, out: &Path, log: &mut dyn FnMut(&str)) -> Result<Recording, Error> {
    let script = HitScript::load(script_path)?;
    let server = Server::bind(portrait, scene, Options { port: 0, ..Options::default() })?;
    let addr = server.local_addr();
    let tick_hz = Options::default().tick_hz;
    std::thread::spawn(move || server.run());
    error::create_dir_all(out)?;
    let fail = |message: String| Error::Mismatch(format!("recording {}: {message}", script_path.display()));
    let mut chrome = Chrome::launch(script.width.unwrap_or(960), script.height.unwrap_or(600)).map_err(fail)?;
    chrome.navigate(&format!("http://{addr}/?record=1")).map_err(fail)?;
    chrome
        .wait_for("window.quaver && window.quaver.ready && window.quaver.frame !== null && window.quaver.frame.paused", Duration::from_secs(60))
        .map_err(fail)?;
    let excitations = chrome.eval("fetch('/portrait.json').then(r => r.json()).then(m => m.excitations.map(e => e.name))").map_err(fail)?;
    let names: Vec<String> = excitations.as_array().map(|a| a.iter().filter_map(|n| n.as_str().map(str::to_string)).collect()).unwrap_or_default();
    let mut hits: Vec<(u64, u32, f32)> = Vec::new();
    for (at_s, call) in script.calls(&names, script_path)? {
        let (e, strength) = match call {
            Call::Plain { excitation } => (excitation, 1.0),
            Call::Scaled { excitation, strength } => (excitation, strength),
            Call::Mix { a, .. } => (a, 1.0),
        };
        hits.push(((at_s * tick_hz).round() as u64, e, strength));
    }
    let frames = script.frames();
    let canvas = chrome
        .eval("(() => { const r = document.querySelector('#view canvas').getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })()")
        .map_err(fail)?;
    let canvas: Vec<u32> = canvas.as_array().map(|a| a.iter().filter_map(|v| v.as_f64()).map(|v| v.max(0.0) as u32).collect()).unwrap_or_default();
    let mut animation = Animation::new(&canvas, script.fps);
    let mut tick = 0u64;
    for frame in 0..frames {
        let target = ((frame as f64 / script.fps) * tick_hz).round() as u64;
        // Advance tick by tick, firing each hit on its tick.
        while tick < target {
            for &(_, e, s) in hits.iter().filter(|h| h.0 == tick) {
                send(&mut chrome, json!({ "hit": e, "strength": s })).map_err(fail)?;
            }
            let until = next_hit(&hits, tick).unwrap_or(target).min(target);
            let steps = (until - tick).max(1);
            send(&mut chrome, json!({ "step": steps })).map_err(fail)?;
            tick += steps;
        }
        let played = tick as f64 / tick_hz;
        chrome.wait_for(&format!("window.quaver.frame.played_s >= {} - 1e-6", played), Duration::from_secs(30)).map_err(fail)?;
        chrome.eval("window.quaver.draw(), true").map_err(fail)?;
        let png = chrome.screenshot().map_err(fail)?;
        animation.add(&png).map_err(fail)?;
        error::write(&out.join(format!("frame-{frame:04}.png")), png)?;
        if frame % 10 == 0 {
            log(&format!("record: frame {frame}/{frames} (t = {played:.2} s)"));
        }
    }
    let draw_ms = chrome.eval("window.quaver.timeDraw(30)").map_err(fail)?.as_f64().unwrap_or(f64::NAN);
    let gif = animation.finish().map_err(fail)?;
    error::write(&out.join("record.gif"), &gif)?;
    Ok(Recording { frames, gif_bytes: gif.len(), draw_ms })
}

/// The canvas of every frame, halved, into one looping GIF.
struct Animation {
    /// x, y, width, height of the canvas on the page, in pixels.
    crop: [u32; 4],
    delay_cs: u16,
    frames: Vec<gif::Frame<'static>>,
    /// The last frame's pixels: a pixel that did not change is left transparent, so the
    /// GIF stores only what moved.
    previous: Vec<u8>,
}

impl Animation {
    fn new(canvas: &[u32], fps: f64) -> Self {
        let crop = match canvas {
            &[x, y, w, h] => [x, y, w, h],
            _ => [0, 0, 0, 0],
        };
        Self { crop, delay_cs: (100.0 / fps).round().max(2.0) as u16, frames: Vec::new(), previous: Vec::new() }
    }

    fn add(&mut self, png_bytes: &[u8]) -> Result<(), String> {
        let mut reader = png::Decoder::new(std::io::Cursor::new(png_bytes)).read_info().map_err(|e| e.to_string())?;
        let mut pixels = vec![0; reader.output_buffer_size().ok_or("screenshot too large")?];
        let info = reader.next_frame(&mut pixels).map_err(|e| e.to_string())?;
        let (width, channels) = (info.width as usize, info.color_type.samples());
        let [x0, y0, w, h] = self.crop.map(|v| v as usize);
        let (w, h) = (w.min(width.saturating_sub(x0)) / 2, h.min((info.height as usize).saturating_sub(y0)) / 2);
        if w == 0 || h == 0 || channels < 3 {
            return Err("the screenshot holds no canvas".into());
        }
        let mut rgba = Vec::with_capacity(4 * w * h);
        for y in 0..h {
            for x in 0..w {
                // The mean of each 2×2 block.
                let mut sum = [0u32; 3];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let at = ((y0 + 2 * y + dy) * width + x0 + 2 * x + dx) * channels;
                    for c in 0..3 {
                        sum[c] += pixels[at + c] as u32;
                    }
                }
                rgba.extend(sum.map(|s| (s / 4) as u8));
                rgba.push(255);
            }
        }
        let mut delta = rgba.clone();
        if self.previous.len() == rgba.len() {
            for (pixel, before) in delta.chunks_exact_mut(4).zip(self.previous.chunks_exact(4)) {
                if pixel == before {
                    pixel[3] = 0;
                }
            }
        }
        self.previous = rgba;
        let mut frame = gif::Frame::from_rgba_speed(w as u16, h as u16, &mut delta, 10);
        frame.delay = self.delay_cs;
        frame.dispose = gif::DisposalMethod::Keep;
        self.frames.push(frame);
        Ok(())
    }

    fn finish(self) -> Result<Vec<u8>, String> {
        let Some(first) = self.frames.first() else { return Err("no frames".into()) };
        let mut out = Vec::new();
        {
            let mut encoder = gif::Encoder::new(&mut out, first.width, first.height, &[]).map_err(|e| e.to_string())?;
            encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| e.to_string())?;
            for frame in &self.frames {
                encoder.write_frame(frame).map_err(|e| e.to_string())?;
            }
        }
        Ok(out)
    }
}

fn next_hit(hits: &[(u64, u32, f32)], tick: u64) -> Option<u64> {
    hits.iter().map(|h| h.0).filter(|&t| t > tick).min()
}

fn send(chrome: &mut Chrome, message: Value) -> Result<(), String> {
    chrome.eval(&format!("window.quaver.send({message})")).map(drop)
}
