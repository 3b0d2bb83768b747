//! Radiance transfer coparameterized with the deformation: ambient occlusion and bent
//! normals ray-cast at states chosen across the library, reduced by PCA to a transfer
//! basis, and tied to the reduced state q by a least-squares map, so the player turns
//! whatever q it shows (sampled, interpolated, blended across a transition or between
//! strengths) into the transfer of that very shape.

mod fit;
pub mod raycast;

use rayon::prelude::*;
use serde::Deserialize;

use crate::pack::PortraitData;
use crate::sim::obstacle::Obstacle;
pub use fit::features;
pub use raycast::{transfer_at, Rays};

/// The scene's `[transfer]` table (docs/SCENE.md); `[output] transfer = true` turns it on.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TransferSpec {
    /// Rays per vertex and state.
    pub rays: usize,
    /// States ray-cast, spread over the library by farthest-point sampling in q.
    pub states: usize,
    /// The transfer basis keeps the fewest modes that miss at most this fraction of the
    /// sampled fields' energy ...
    pub energy_tolerance: f64,
    /// ... and at most this many.
    pub max_rank: usize,
    /// Store the bent normal next to AO (4 values per vertex instead of 1).
    pub bent_normal: bool,
    /// Scripts per regime played through the portrait (seeded apart from the walks, the
    /// tuning and `quaver eval`) whose states join the candidates: the player shows
    /// states no stored sample is (a hit's fading mismatch, blends), dense bursts most.
    pub played_scripts: usize,
}

impl Default for TransferSpec {
    fn default() -> Self {
        Self { rays: 128, states: 256, energy_tolerance: 1e-3, max_rank: 12, bent_normal: true, played_scripts: 4 }
    }
}

pub use crate::pack::transfer::{feature_count, TransferData, MAX_RANK};

/// How well the stored transfer matches ray casts at states it was not fitted to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TransferReport {
    pub states: usize,
    pub rays: usize,
    pub channels: usize,
    pub rank: usize,
    pub order: usize,
    /// Energy of the sampled fields the basis keeps.
    pub captured: f64,
    /// Over the held-out eighth of the states, per vertex: mean and p95 |ΔAO|, mean
    /// bent-normal angle (degrees).
    pub held_out_ao_mean: f64,
    pub held_out_ao_p95: f64,
    pub held_out_bent_deg: f64,
    /// The same for the linear map, when the quadratic one was chosen (or the other
    /// way round): what the choice bought.
    pub other_order_ao_mean: f64,
    /// Mean |ΔAO| between the rest state and the states sampled: how much there is to
    /// capture at all.
    pub ao_variation: f64,
    pub seconds: f64,
}

impl TransferReport {
    pub fn line(&self) -> String {
        format!(
            "transfer: {} states x {} rays ({} value{} per vertex), r_t = {} ({:.3}% of the variation kept), {} map; held-out states: AO error mean {:.4} p95 {:.4}{} (the {} map: {}; AO varies {:.4} from rest), {:.1} s",
            self.states,
            self.rays,
            self.channels,
            if self.channels == 1 { "" } else { "s" },
            self.rank,
            100.0 * self.captured,
            if self.order == 2 { "quadratic" } else { "linear" },
            self.held_out_ao_mean,
            self.held_out_ao_p95,
            if self.channels == 4 { format!(", bent normal {:.1} deg", self.held_out_bent_deg) } else { String::new() },
            if self.order == 2 { "linear" } else { "quadratic" },
            OrNa(self.other_order_ao_mean),
            self.ao_variation,
            self.seconds
        )
    }
}

/// A value, or "n/a" for NaN (a fit that was not tried).
struct OrNa(f64);

impl std::fmt::Display for OrNa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0.is_nan() {
            write!(f, "n/a, too few states")
        } else {
            write!(f, "{:.4}", self.0)
        }
    }
}

/// The render positions at `q`: rest + U q (U vertex-major as `PortraitData` has it).
pub fn positions_at(data: &PortraitData, q: &[f32]) -> Vec<f32> {
    let r = data.reduced_dim;
    data.rest_positions
        .chunks_exact(3)
        .zip(data.basis.chunks_exact(3 * r))
        .flat_map(|(p, u)| (0..3).map(move |a| p[a] + (0..r).map(|i| u[3 * i + a] * q[i]).sum::<f32>()))
        .collect()
}

/// Ray-casts transfer at states spread over `data`'s library and `played` (states the
/// player showed) and fits `XFER` to them; `progress` hears each state cast. `None`
/// when the portrait has no triangles.
pub fn bake_transfer(
    data: &PortraitData,
    played: &[Vec<f32>],
    obstacles: &[Obstacle],
    spec: &TransferSpec,
    progress: &(dyn Fn() + Sync),
) -> Option<(TransferData, TransferReport)> {
    if data.triangles.is_empty() {
        return None;
    }
    let started = std::time::Instant::now();
    let rays = Rays { count: spec.rays.max(1), bent_normal: spec.bent_normal };
    let r = data.reduced_dim;
    let q0 = data.forces[0].rest_q.clone();
    let candidates: Vec<&[f32]> = data
        .forces
        .iter()
        .map(|f| f.rest_q.as_slice())
        .chain(data.irfs.iter().flat_map(|irf| irf.q.chunks_exact(r)))
        .chain(played.iter().map(Vec::as_slice))
        .collect();
    let chosen = fit::farthest_points(&candidates, data.forces.len(), spec.states.max(data.forces.len() + 1));
    let states: Vec<Vec<f32>> = chosen.iter().map(|&i| candidates[i].to_vec()).collect();
    let cast = |q: &[f32]| {
        let fields = transfer_at(&positions_at(data, q), &data.triangles, obstacles, rays);
        progress();
        fields
    };
    let fields: Vec<Vec<f32>> = states.par_iter().map(|q| cast(q)).collect();
    // The first state chosen is force 0's rest state, q0 itself.
    let rest = fields[0].clone();
    let rest_states = data.forces.len();
    let (transfer, mut report) = fit::fit(&q0, &rest, &states, &fields, rest_states, rays.channels(), spec);
    report.rays = rays.count;
    report.seconds = started.elapsed().as_secs_f64();
    Some((transfer, report))
}

impl TransferData {
    /// Transfer per vertex at reduced state `q` ([vertex][channel]), as the player
    /// computes it (in f64).
    pub fn evaluate(&self, q: &[f32]) -> Vec<f32> {
        let phi = features(q, &self.q0, self.order);
        let c: Vec<f64> = self.map.chunks_exact(phi.len()).map(|row| row.iter().zip(&phi).map(|(w, f)| *w as f64 * f).sum()).collect();
        let (v, rank) = (self.rest.len() / self.channels, self.rank);
        let value =
            |i: usize, k: usize| (self.rest[k * v + i] as f64 + (0..rank).map(|j| self.basis[(k * rank + j) * v + i] as f64 * c[j]).sum::<f64>()) as f32;
        let mut out: Vec<f32> = (0..v).flat_map(|i| (0..self.channels).map(move |k| (i, k))).map(|(i, k)| value(i, k)).collect();
        for cell in out.chunks_exact_mut(self.channels) {
            cell[0] = cell[0].clamp(0.0, 1.0);
            if self.channels == 4 {
                let n = (cell[1] * cell[1] + cell[2] * cell[2] + cell[3] * cell[3]).sqrt();
                if n > 0.0 {
                    cell[1..].iter_mut().for_each(|x| *x /= n);
                }
            }
        }
        out
    }
}
