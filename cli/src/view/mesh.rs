//! What the page fetches once: `/portrait.json` (counts, names, hit points, obstacles,
//! where each array sits) and `/portrait.bin` (the arrays, f32 or u32, little-endian),
//! laid out as the page's textures want them.

use quaver::Portrait;
use quaver_bake::scene::{ObstacleSpec, Scene};
use serde_json::{json, Value};

use super::Options;

/// Texels per row of the page's data textures (WebGL2 guarantees 2048).
pub(crate) const TEXTURE_WIDTH: usize = 2048;

/// Arrays appended one after another, each recorded as {offset, length} in elements.
struct Blob {
    bytes: Vec<u8>,
    layout: serde_json::Map<String, Value>,
}

impl Blob {
    fn push_f32(&mut self, name: &str, values: impl IntoIterator<Item = f32>) {
        let offset = self.bytes.len() / 4;
        self.bytes.extend(values.into_iter().flat_map(f32::to_le_bytes));
        self.layout.insert(name.into(), json!({ "offset": offset, "length": self.bytes.len() / 4 - offset }));
    }

    fn push_u32(&mut self, name: &str, values: &[u32]) {
        let offset = self.bytes.len() / 4;
        self.bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
        self.layout.insert(name.into(), json!({ "offset": offset, "length": values.len() }));
    }
}

/// Texels `count` padded to whole rows of `TEXTURE_WIDTH`, and the row count.
fn rows(count: usize) -> usize {
    count.div_ceil(TEXTURE_WIDTH).max(1)
}

pub(crate) fn describe(p: &Portrait<'_>, scene: Option<&Scene>, options: &Options) -> (String, Vec<u8>) {
    let m = p.meta();
    let (v, r) = (m.vertex_count as usize, p.reduced_dim());
    let mut blob = Blob { bytes: Vec::new(), layout: serde_json::Map::new() };
    let rest = p.rest_positions();
    blob.push_f32("rest", rest.iter().copied());
    // U as RGBA texels, texel v·r + i = (U[v][i][x], U[v][i][y], U[v][i][z], 0).
    let basis_rows = rows(v * r);
    blob.push_f32(
        "basis",
        (0..basis_rows * TEXTURE_WIDTH).flat_map(|t| {
            let (vertex, mode) = (t / r, t % r);
            let at = |a| if vertex < v { p.basis_value(vertex, mode, a).unwrap_or(0.0) } else { 0.0 };
            [at(0), at(1), at(2), 0.0]
        }),
    );
    let triangles = p.triangles().map(|t| t.indices().to_vec()).unwrap_or_default();
    blob.push_u32("triangles", &triangles);
    let normals = p.normal_basis();
    if let Some((normal_rest, normal_basis)) = normals {
        blob.push_f32("normal_rest", normal_rest.iter().copied());
        blob.push_f32(
            "normal_basis",
            (0..basis_rows * TEXTURE_WIDTH).flat_map(|t| {
                let at = |a| normal_basis.get(3 * t + a).copied().unwrap_or(0.0);
                [at(0), at(1), at(2), 0.0]
            }),
        );
    }
    let transfer = p.transfer().map(|t| {
        // Ambient occlusion only (channel 0): rest[V], basis texel i·V + v.
        blob.push_f32("transfer_rest", t.rest[..v].iter().copied());
        let rank = t.rank as usize;
        let count = rows(rank * v) * TEXTURE_WIDTH;
        blob.push_f32("transfer_basis", (0..count).map(|k| if k < rank * v { t.basis[k] } else { 0.0 }));
        json!({ "channels": t.channels, "rank": t.rank, "rows": rows(rank * v) })
    });
    let (lo, hi) = extent(rest);
    let meta = json!({
        "vertex_count": v,
        "reduced_dim": r,
        "tick_hz": options.tick_hz,
        "sample_dt_s": m.sample_dt_s,
        "texture_width": TEXTURE_WIDTH,
        "basis_rows": basis_rows,
        "triangle_count": triangles.len() / 3,
        "normals": normals.is_some(),
        "transfer": transfer,
        "bounds": p.bounds().is_some(),
        "landings": p.landing(0).is_some(),
        "extent": { "min": lo, "max": hi },
        "excitations": (0..m.excitation_count).map(|e| excitation(p, e)).collect::<Vec<_>>(),
        "obstacles": scene.map(obstacles).unwrap_or_default(),
        "up": up(p),
        "layout": blob.layout,
    });
    (meta.to_string(), blob.bytes)
}

fn extent(rest: &[f32]) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in rest.chunks_exact(3) {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

/// The excitation's name, or "excitation E" where the portrait names none.
pub(super) fn label(p: &Portrait<'_>, e: u32) -> String {
    p.name(e).map(str::to_string).unwrap_or_else(|| format!("excitation {e}"))
}

/// Name, force, strength range and where on the body it strikes: the positions in the
/// start state of the excitation's first IRF weighted by the fourth power of how far each
/// vertex moves over its first samples (the hit region moves first and most).
fn excitation(p: &Portrait<'_>, e: u32) -> Value {
    let ex = p.excitation(e);
    let name = label(p, e);
    let range = p.strength_range(e);
    let point = ex.and_then(|ex| hit_point(p, ex.irf_first));
    // Members of a strength family play through their head's excite_scaled.
    let family = p.strength_of(e).map_or(e, |(family, _)| family);
    let strengths = range.filter(|(a, b)| a < b).map(|(a, b)| [a, b]);
    json!({ "index": e, "name": name, "force": ex.map(|x| x.force), "family": family, "strengths": strengths, "point": point })
}

fn hit_point(p: &Portrait<'_>, j: u32) -> Option<[f32; 3]> {
    let r = p.reduced_dim();
    let (mut a, mut b) = (vec![0.0f32; r], vec![0.0f32; r]);
    let later = p.irf(j)?.sample_count.saturating_sub(1).min(2);
    if later == 0 || !p.sample(j, 0, false, &mut a) || !p.sample(j, later, false, &mut b) {
        return None;
    }
    let rest = p.rest_positions();
    let (mut sum, mut weight) = ([0.0f64; 3], 0.0f64);
    for (vertex, rest) in rest.chunks_exact(3).enumerate() {
        // How far it moves, and where it is in the IRF's start state (a body at rest sags
        // under its load), from one read of its basis rows.
        let (mut moved, mut start) = ([0.0f64; 3], [0.0f64; 3]);
        for axis in 0..3 {
            for i in 0..r {
                let u = p.basis_value(vertex, i, axis).unwrap_or(0.0) as f64;
                moved[axis] += (b[i] - a[i]) as f64 * u;
                start[axis] += a[i] as f64 * u;
            }
        }
        let d2: f64 = moved.iter().map(|d| d * d).sum();
        let w = d2 * d2;
        weight += w;
        for axis in 0..3 {
            sum[axis] += w * (rest[axis] as f64 + start[axis]);
        }
    }
    (weight > 0.0).then(|| sum.map(|s| (s / weight) as f32))
}

/// The portrait's up axis (what the bake's gravity pulled against).
fn up(p: &Portrait<'_>) -> [f32; 3] {
    p.meta().up.vector()
}

fn obstacles(scene: &Scene) -> Vec<Value> {
    scene
        .obstacles
        .iter()
        .map(|o| match o {
            ObstacleSpec::Plane { point, normal } => json!({ "kind": "plane", "point": point, "normal": normal }),
            ObstacleSpec::Sphere { center, radius } => json!({ "kind": "sphere", "center": center, "radius": radius }),
            ObstacleSpec::Box { min, max } => json!({ "kind": "box", "min": min, "max": max }),
        })
        .collect()
}
