//! The baker's pictures of a mesh: triangles filled with a depth buffer and shaded by a
//! fixed light (two-sided Lambert, Gouraud-interpolated), optionally darkened per vertex
//! (ambient occlusion), in a three-quarter view fitted to the positions shown. A canvas
//! holds palette indices, so one drawing becomes an indexed PNG or a GIF frame.

use glam::{DVec2, DVec3};

/// Shades of one colour ramp in the palette.
const LEVELS: usize = 50;
/// Palette index of the background.
pub const BACKGROUND: u8 = 0;
/// Palette index of black ink (time bars, frames).
pub const INK: u8 = 1;

/// A colour ramp: shade 0 is `dark`, shade 1 is `light`.
#[derive(Clone, Copy, Debug)]
pub struct Ramp {
    pub dark: [u8; 3],
    pub light: [u8; 3],
}

/// The ramps of every picture: the simulation, the playback, neutral grey (AO), and a
/// white-to-red scale of error.
pub const SIMULATION: usize = 0;
pub const PLAYBACK: usize = 1;
pub const GREY: usize = 2;
pub const ERROR: usize = 3;
const RAMPS: [Ramp; 4] = [
    Ramp { dark: [10, 40, 80], light: [150, 200, 245] },
    Ramp { dark: [90, 35, 0], light: [255, 200, 140] },
    Ramp { dark: [0, 0, 0], light: [255, 255, 255] },
    Ramp { dark: [255, 255, 255], light: [215, 25, 28] },
];

/// A palette (RGB triples) for `background`: background, ink, then `LEVELS` shades of
/// each ramp.
pub fn palette(background: [u8; 3]) -> Vec<u8> {
    let mut p = background.to_vec();
    p.extend([40, 40, 40]);
    for ramp in RAMPS {
        for level in 0..LEVELS {
            let t = level as f64 / (LEVELS - 1) as f64;
            p.extend((0..3).map(|c| (ramp.dark[c] as f64 + t * (ramp.light[c] as f64 - ramp.dark[c] as f64)).round() as u8));
        }
    }
    p
}

/// The palette index of shade `t` in [0, 1] of ramp `ramp`.
pub fn shade(ramp: usize, t: f64) -> u8 {
    (2 + ramp * LEVELS + (t.clamp(0.0, 1.0) * (LEVELS - 1) as f64).round() as usize) as u8
}

/// The ramp and shade level of a palette index, or `None` for background and ink.
pub fn ramp_of(index: u8) -> Option<(usize, usize)> {
    let i = (index as usize).checked_sub(2)?;
    (i < RAMPS.len() * LEVELS).then_some((i / LEVELS, i % LEVELS))
}

/// An orthographic three-quarter view: the camera looks down at 25° from 35° around the
/// up axis, and every position shown fits a square of `size` pixels.
#[derive(Clone, Copy, Debug)]
pub struct View {
    right: DVec3,
    up: DVec3,
    toward: DVec3,
    lo: DVec2,
    scale: f64,
    offset: DVec2,
}

impl View {
    /// The view of `points` seen with `up` upwards on screen, fitted into `size` pixels
    /// with a margin.
    pub fn fit<'a>(points: impl IntoIterator<Item = &'a DVec3>, up: DVec3, size: f64) -> View {
        let up = up.normalize_or(DVec3::Z);
        let side = if up.dot(DVec3::X).abs() < 0.9 { DVec3::X } else { DVec3::Y };
        let front = up.cross(side).normalize();
        let side = front.cross(up);
        let (yaw, pitch) = (35f64.to_radians(), 25f64.to_radians());
        // Toward the camera: in front, turned about up, raised.
        let level = front * yaw.cos() + side * yaw.sin();
        let toward = (level * pitch.cos() + up * pitch.sin()).normalize();
        let right = up.cross(toward).normalize();
        let screen_up = toward.cross(right);
        let mut view = View { right, up: screen_up, toward, lo: DVec2::ZERO, scale: 1.0, offset: DVec2::ZERO };
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in points {
            let s = DVec2::new(p.dot(right), p.dot(screen_up));
            lo = lo.min(s);
            hi = hi.max(s);
        }
        if !lo.is_finite() {
            return view;
        }
        let extent = (hi - lo).max_element().max(1e-9);
        view.lo = lo;
        view.scale = 0.9 * size / extent;
        // Centred in the square.
        view.offset = DVec2::splat(0.05 * size) + 0.5 * (DVec2::splat(0.9 * size) - (hi - lo) * view.scale);
        view
    }

    /// The world-space step of one pixel along the screen's x (`axis` 0) or y (1).
    pub fn pixel_axis(&self, axis: usize) -> DVec3 {
        [self.right, self.up][axis.min(1)] / self.scale
    }

    /// Pixel x, pixel y (down) and depth (larger is nearer) of `p`, in a square of `size`.
    fn project(&self, p: DVec3, size: f64) -> DVec3 {
        let s = (DVec2::new(p.dot(self.right), p.dot(self.up)) - self.lo) * self.scale + self.offset;
        DVec3::new(s.x, size - s.y, p.dot(self.toward))
    }
}

/// A picture of palette indices with a depth buffer.
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
    depth: Vec<f64>,
}

/// One mesh to draw into a square of a canvas.
pub struct Mesh<'a> {
    pub positions: &'a [DVec3],
    pub triangles: &'a [[u32; 3]],
    pub ramp: usize,
    /// Per vertex, a factor in [0, 1] on the shade (ambient occlusion), or `None`.
    pub tint: Option<&'a [f32]>,
    /// How much the light shades it: 1 full Lambert, 0 only the tint.
    pub lit: f64,
}

impl Canvas {
    pub fn new(width: usize, height: usize) -> Canvas {
        Canvas { width, height, pixels: vec![BACKGROUND; width * height], depth: vec![f64::NEG_INFINITY; width * height] }
    }

    /// Sets one pixel, ignoring any outside the canvas.
    pub fn set(&mut self, x: i64, y: i64, index: u8) {
        if (0..self.width as i64).contains(&x) && (0..self.height as i64).contains(&y) {
            self.pixels[y as usize * self.width + x as usize] = index;
        }
    }

    /// Draws `mesh` in the square of `size` pixels whose top left corner is (`x0`, `y0`),
    /// seen through `view`.
    pub fn mesh(&mut self, view: &View, x0: usize, y0: usize, size: usize, mesh: &Mesh<'_>) {
        // A light over the camera's right shoulder.
        let light = (view.toward + 0.5 * view.up + 0.4 * view.right).normalize();
        for tri in mesh.triangles {
            let Some(corners) = tri.iter().map(|&v| mesh.positions.get(v as usize).copied()).collect::<Option<Vec<DVec3>>>() else { continue };
            let normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]).normalize_or_zero();
            let lambert = normal.dot(light).abs();
            let lit = 1.0 - mesh.lit * (1.0 - (0.3 + 0.7 * lambert));
            let value = |k: usize| lit * mesh.tint.and_then(|t| t.get(tri[k] as usize)).map_or(1.0, |&a| a.clamp(0.0, 1.0) as f64);
            let p: Vec<DVec3> = corners.iter().map(|&c| view.project(c, size as f64)).collect();
            self.triangle([p[0], p[1], p[2]], [value(0), value(1), value(2)], x0, y0, size, mesh.ramp);
        }
    }

    /// Fills one projected triangle, clipped to its square, interpolating shade and depth.
    #[allow(clippy::too_many_arguments)]
    fn triangle(&mut self, p: [DVec3; 3], value: [f64; 3], x0: usize, y0: usize, size: usize, ramp: usize) {
        let area = (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[2].x - p[0].x) * (p[1].y - p[0].y);
        if area.abs() < 1e-12 {
            return;
        }
        let lo = p.iter().fold(DVec2::splat(f64::INFINITY), |m, q| m.min(q.truncate())).max(DVec2::ZERO);
        let hi = p.iter().fold(DVec2::splat(f64::NEG_INFINITY), |m, q| m.max(q.truncate())).min(DVec2::splat(size as f64 - 1.0));
        if lo.x > hi.x || lo.y > hi.y {
            return;
        }
        for y in lo.y.floor() as usize..=hi.y.ceil() as usize {
            for x in lo.x.floor() as usize..=hi.x.ceil() as usize {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((p[1].x - px) * (p[2].y - py) - (p[2].x - px) * (p[1].y - py)) / area;
                let w1 = ((p[2].x - px) * (p[0].y - py) - (p[0].x - px) * (p[2].y - py)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 || x >= size || y >= size {
                    continue;
                }
                let (cx, cy) = (x0 + x, y0 + y);
                if cx >= self.width || cy >= self.height {
                    continue;
                }
                let at = cy * self.width + cx;
                let depth = w0 * p[0].z + w1 * p[1].z + w2 * p[2].z;
                if depth > self.depth[at] {
                    self.depth[at] = depth;
                    self.pixels[at] = shade(ramp, w0 * value[0] + w1 * value[1] + w2 * value[2]);
                }
            }
        }
    }

    /// The canvas as an indexed PNG with `palette`.
    pub fn png(&self, palette: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
            encoder.set_color(png::ColorType::Indexed);
            encoder.set_depth(png::BitDepth::Eight);
            encoder.set_palette(palette.to_vec());
            let mut writer = encoder.write_header()?;
            writer.write_image_data(&self.pixels)?;
        }
        Ok(out)
    }
}

/// An SVG that shows `png` (width × height pixels) with text labels over it: each
/// (x, y, text) in pixels, centred at x.
pub fn labelled_svg(png: &[u8], width: usize, height: usize, labels: &[(f64, f64, String)]) -> String {
    use base64::Engine;
    let mut svg = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{width}' height='{height}' font-family='sans-serif' font-size='12'>\n<image width='{width}' height='{height}' href='data:image/png;base64,{}'/>\n",
        base64::engine::general_purpose::STANDARD.encode(png)
    );
    for (x, y, text) in labels {
        svg += &format!("<text x='{x:.0}' y='{y:.0}' text-anchor='middle'>{text}</text>\n");
    }
    svg + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit squares (two triangles each) facing y, at y = 0 and y = 1.
    fn squares() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        for y in [0.0, 1.0] {
            p.extend([DVec3::new(0.0, y, 0.0), DVec3::new(1.0, y, 0.0), DVec3::new(1.0, y, 1.0), DVec3::new(0.0, y, 1.0)]);
        }
        (p, vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    }

    #[test]
    fn nearer_triangles_cover_farther_ones_and_the_tint_darkens() {
        let (p, t) = squares();
        let view = View::fit(&p, DVec3::Z, 64.0);
        let mut canvas = Canvas::new(64, 64);
        // The camera sits toward +y: the square at y = 1 (the playback's colour) is in
        // front of the one at y = 0 (the simulation's); in either order of drawing, the
        // near one shows where they overlap.
        for order in [[0usize, 1], [1, 0]] {
            canvas = Canvas::new(64, 64);
            for k in order {
                canvas.mesh(&view, 0, 0, 64, &Mesh { positions: &p, triangles: &t[2 * k..2 * k + 2], ramp: [SIMULATION, PLAYBACK][k], tint: None, lit: 1.0 });
            }
            let centre = canvas.pixels[32 * 64 + 32];
            assert!((shade(PLAYBACK, 0.0)..=shade(PLAYBACK, 1.0)).contains(&centre), "order {order:?}: centre index {centre}");
        }
        assert!(canvas.pixels.contains(&BACKGROUND));
        // Half occluded: the shade halves where the tint does.
        let mut dark = Canvas::new(64, 64);
        let tint = vec![0.5f32; 8];
        dark.mesh(&view, 0, 0, 64, &Mesh { positions: &p, triangles: &t[..2], ramp: GREY, tint: Some(&tint), lit: 0.0 });
        assert_eq!(dark.pixels[32 * 64 + 32], shade(GREY, 0.5));
        let png = dark.png(&palette([255, 255, 255])).unwrap();
        assert!(png.starts_with(b"\x89PNG"));
    }
}
