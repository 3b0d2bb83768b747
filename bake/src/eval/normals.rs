//! How far each way of shading the played mesh is from its triangle normals, on every
//! held-out script: the ring frames (`RING`: `qv_player_frames` on the CPU, the
//! `quaver_ring_*` shader functions on the GPU), the per-vertex triangle normals of
//! `qv_player_normals` (`TRIS`), and the linear normal basis (`NBAS`, a morph target's
//! NORMAL deltas), which rotates nothing and flips at large rotations.
//!
//! The reference is the triangle normals honouring the asset's smoothing: at each vertex
//! the area-weighted normal of the triangles of its smoothing group (the corners at its
//! rest position whose rest normals agree: smooth across a UV seam, hard at a hard edge),
//! of the played positions (what the shape on screen should show) and of the simulated
//! ones (what the physics shows). Tangents are judged against the deformed mesh's own UV
//! tangents (∂p/∂u over the same triangles, made orthogonal to the reference normal).

use glam::{DVec3, Vec3};
use quaver::sections::attributes::Kind;
use quaver::Portrait;

use super::playback::played_frames;
use super::score::percentile;
use super::script::Regime;
use super::truth::Truth;
use crate::error::{Error, Result};

/// Angles in degrees over every vertex on a triangle and every frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Angles {
    pub mean_deg: f64,
    pub p95_deg: f64,
    pub max_deg: f64,
}

impl Angles {
    fn of(mut angles: Vec<f64>) -> Self {
        let mean = angles.iter().sum::<f64>() / angles.len().max(1) as f64;
        let max = angles.iter().copied().fold(0.0, f64::max);
        Self { mean_deg: mean, p95_deg: percentile(&mut angles, 0.95), max_deg: max }
    }
}

/// One way of shading, in one regime.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalsRow {
    pub method: &'static str,
    pub regime: Regime,
    /// Against the triangle normals of the played mesh.
    pub played: Angles,
    /// Against the triangle normals of the simulated mesh.
    pub simulated: Angles,
}

pub const FRAMES: &str = "ring frames (RING; qv_player_frames, quaver_ring_normal on the GPU)";
pub const TRIANGLES: &str = "per-vertex triangle normals (TRIS; qv_player_normals)";
pub const LINEAR: &str = "linear normal basis (NBAS; morph-target NORMAL deltas)";
pub const TANGENTS: &str = "ring tangents (RING + VTAN; quaver_ring_tangent on the GPU)";

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

/// The reference normals and (with UVs) tangents of the mesh at `positions`.
struct Reference {
    normals: Vec<DVec3>,
    tangents: Vec<DVec3>,
}

struct Mesh {
    triangles: Vec<[u32; 3]>,
    groups: Vec<Vec<u32>>,
    /// Each vertex's own triangles.
    around: Vec<Vec<u32>>,
    uv: Option<Vec<[f32; 2]>>,
}

impl Mesh {
    fn reference(&self, positions: &[DVec3]) -> Reference {
        let v = positions.len();
        let (mut own_n, mut own_t) = (vec![DVec3::ZERO; v], vec![DVec3::ZERO; v]);
        for w in 0..v {
            for &t in &self.around[w] {
                let [a, b, c] = self.triangles[t as usize];
                let (pa, pb, pc) = (positions[a as usize], positions[b as usize], positions[c as usize]);
                own_n[w] += (pb - pa).cross(pc - pa);
                if let Some(uv) = &self.uv {
                    // ∂p/∂u of the triangle from its corners' own UVs.
                    let (ua, ub, uc) = (uv[a as usize], uv[b as usize], uv[c as usize]);
                    let (du1, dv1, du2, dv2) = ((ub[0] - ua[0]) as f64, (ub[1] - ua[1]) as f64, (uc[0] - ua[0]) as f64, (uc[1] - ua[1]) as f64);
                    let det = du1 * dv2 - du2 * dv1;
                    if det != 0.0 {
                        own_t[w] += ((pb - pa) * dv2 - (pc - pa) * dv1) / det;
                    }
                }
            }
        }
        let normals: Vec<DVec3> = self.groups.iter().map(|g| g.iter().map(|&w| own_n[w as usize]).sum::<DVec3>().normalize_or_zero()).collect();
        let tangents = self
            .groups
            .iter()
            .zip(&normals)
            .map(|(g, n)| {
                let t: DVec3 = g.iter().map(|&w| own_t[w as usize]).sum();
                (t - *n * n.dot(t)).normalize_or_zero()
            })
            .collect();
        Reference { normals, tangents }
    }
}

/// Every method's angles per regime, over every script of `truth`; `None` for a portrait
/// without triangles.
pub fn normals_study(truth: &Truth, portrait_bytes: &[u8]) -> Result<Option<Vec<NormalsRow>>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let Some(tris) = portrait.triangles() else { return Ok(None) };
    let (n, r) = (portrait.meta().vertex_count as usize, portrait.reduced_dim());
    let triangles: Vec<[u32; 3]> = tris.indices().chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let rest_normals: Option<Vec<[f32; 3]>> =
        portrait.attribute(Kind::Normal).and_then(|a| a.set(0)).map(|s| s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect());
    let mut around = vec![Vec::new(); n];
    for (t, tri) in triangles.iter().enumerate() {
        for &c in tri {
            around[c as usize].push(t as u32);
        }
    }
    let uv = portrait.attribute(Kind::TexCoord).and_then(|a| a.set(0)).map(|s| s.chunks_exact(2).map(|c| [c[0], c[1]]).collect());
    let mesh = Mesh { groups: crate::pack::ring::smoothing_groups(portrait.rest_positions(), rest_normals.as_deref()), triangles, around, uv };
    let basis: Vec<f32> = (0..n * r * 3).map(|k| portrait.basis_value(k / (3 * r), (k / 3) % r, k % 3).unwrap_or(0.0)).collect();
    let (n0, derivatives) = crate::pack::normal_basis(portrait.rest_positions(), &basis, r, &mesh.triangles);
    let on_triangle: Vec<bool> = mesh.groups.iter().map(|g| g.iter().any(|&w| !mesh.around[w as usize].is_empty())).collect();
    let with_tangents = portrait.ring().is_some() && portrait.attribute(Kind::Tangent).is_some() && mesh.uv.is_some();
    let mut rows = Vec::new();
    for regime in Regime::ALL {
        // Per method: angles against the played and the simulated reference.
        let mut angles: Vec<(&'static str, Vec<f64>, Vec<f64>)> = Vec::new();
        let mut add = |method: &'static str, played: f64, simulated: f64| match angles.iter_mut().find(|a| a.0 == method) {
            Some(a) => {
                a.1.push(played);
                a.2.push(simulated);
            }
            None => angles.push((method, vec![played], vec![simulated])),
        };
        for (s, script) in truth.scripts.iter().enumerate().filter(|(_, s)| s.regime == regime) {
            let frames = played_frames(portrait_bytes, script, truth.frame_dt_s as f32)?;
            let (mut exact, mut ring_n, mut ring_t) = (vec![0.0f32; 3 * n], vec![0.0f32; 3 * n], vec![0.0f32; 4 * n]);
            for (frame, simulated) in frames.iter().zip(&truth.frames[s]) {
                let played: Vec<DVec3> = frame.xyz.chunks_exact(3).map(|c| Vec3::from_slice(c).as_dvec3()).collect();
                let (reference, sim) = (mesh.reference(&played), mesh.reference(simulated));
                quaver::surface::normals(&portrait, &frame.q, Some(&frame.xyz), 0, n as u32, &mut exact).map_err(|s| Error::player("normals", s))?;
                let frames_ok = portrait.ring().is_some()
                    && quaver::frames::frames(&portrait, &frame.xyz, 0, n as u32, &mut ring_n, with_tangents.then_some(&mut ring_t[..])).is_ok();
                for v in (0..n).filter(|&v| on_triangle[v]) {
                    let (want, want_sim) = (reference.normals[v], sim.normals[v]);
                    let at = |a: &[f32], k: usize| DVec3::new(a[k * v] as f64, a[k * v + 1] as f64, a[k * v + 2] as f64);
                    let triangle = at(&exact, 3);
                    add(TRIANGLES, angle(triangle, want), angle(triangle, want_sim));
                    let mut linear = DVec3::new(n0[3 * v] as f64, n0[3 * v + 1] as f64, n0[3 * v + 2] as f64);
                    for (i, &qi) in frame.q.iter().enumerate() {
                        let d = &derivatives[(v * r + i) * 3..(v * r + i) * 3 + 3];
                        linear += DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64) * qi as f64;
                    }
                    add(LINEAR, angle(linear, want), angle(linear, want_sim));
                    if frames_ok {
                        let ring = at(&ring_n, 3);
                        add(FRAMES, angle(ring, want), angle(ring, want_sim));
                        if with_tangents && reference.tangents[v] != DVec3::ZERO {
                            let t = at(&ring_t, 4);
                            add(TANGENTS, angle(t, reference.tangents[v]), angle(t, sim.tangents[v]));
                        }
                    }
                }
            }
        }
        rows.extend(angles.into_iter().map(|(method, played, simulated)| NormalsRow {
            method,
            regime,
            played: Angles::of(played),
            simulated: Angles::of(simulated),
        }));
    }
    Ok(Some(rows))
}

/// The study as a Markdown table.
pub fn markdown(rows: &[NormalsRow]) -> String {
    let mut s =
        String::from("| regime | method | played: mean | p95 | max | simulated: mean | p95 | max |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for row in rows {
        let (p, m) = (row.played, row.simulated);
        s += &format!(
            "| {} | {} | {:.2}° | {:.2}° | {:.1}° | {:.2}° | {:.2}° | {:.1}° |\n",
            row.regime.name(),
            row.method,
            p.mean_deg,
            p.p95_deg,
            p.max_deg,
            m.mean_deg,
            m.p95_deg,
            m.max_deg
        );
    }
    s
}
