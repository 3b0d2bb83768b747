//! The transfer basis (PCA of ray-cast fields about the rest field) and the map from the
//! reduced state to its coordinates (ridge least squares on monomials of q − q0),
//! with the order of the map chosen on held-out states.

use faer::{Mat, Side};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::{TransferReport, TransferSpec};
use crate::pack::transfer::{feature_count, TransferData, MAX_RANK};

/// Monomials of d = q − q0 up to `order`: d_i, then (order 2) d_i d_j for i ≤ j, i
/// outer. The player evaluates the same list in the same order.
pub fn features(q: &[f32], q0: &[f32], order: usize) -> Vec<f64> {
    let d: Vec<f64> = q.iter().zip(q0).map(|(a, b)| *a as f64 - *b as f64).collect();
    let mut phi = d.clone();
    if order == 2 {
        for i in 0..d.len() {
            for j in i..d.len() {
                phi.push(d[i] * d[j]);
            }
        }
    }
    phi
}

/// `m` of `candidates` spread by farthest-point sampling (Euclidean in q), the first
/// `forced` always among them, ties to the lowest index. Returns indices in pick order.
pub fn farthest_points(candidates: &[&[f32]], forced: usize, m: usize) -> Vec<usize> {
    let dist2 = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum::<f64>();
    let mut nearest = vec![f64::INFINITY; candidates.len()];
    let mut picked: Vec<usize> = Vec::new();
    let take = |i: usize, picked: &mut Vec<usize>, nearest: &mut Vec<f64>| {
        picked.push(i);
        nearest.par_iter_mut().zip(candidates.par_iter()).for_each(|(n, c)| *n = n.min(dist2(c, candidates[i])));
    };
    for i in 0..forced.min(candidates.len()) {
        take(i, &mut picked, &mut nearest);
    }
    while picked.len() < m.min(candidates.len()) {
        let (best, far) = nearest.iter().enumerate().fold((0, -1.0), |(bi, bd), (i, &d)| if d > bd { (i, d) } else { (bi, bd) });
        if far <= 0.0 {
            break; // every candidate left repeats one picked
        }
        take(best, &mut picked, &mut nearest);
    }
    picked
}

/// How much more a rest state counts in the map's least squares than a sampled one:
/// a body at rest is what players see most.
const REST_WEIGHT: f64 = 8.0;

/// Fits `XFER` to the ray-cast `fields` at `states` (the first `rest_states` of them the
/// forces' rest states), about the `rest` field at `q0`.
pub fn fit(
    q0: &[f32],
    rest: &[f32],
    states: &[Vec<f32>],
    fields: &[Vec<f32>],
    rest_states: usize,
    channels: usize,
    spec: &TransferSpec,
) -> (TransferData, TransferReport) {
    let r = q0.len();
    let all: Vec<usize> = (0..states.len()).collect();
    let (train, test): (Vec<usize>, Vec<usize>) = all.iter().partition(|&&s| s < rest_states || s % 8 != 7);
    let orders: Vec<usize> = [1, 2].into_iter().filter(|&o| o == 1 || train.len() >= 2 * feature_count(r, o)).collect();
    // One reduction of the training fields serves every order tried.
    let reduced = reduce(rest, fields, &train, spec);
    let scored: Vec<(usize, Errors)> = orders
        .iter()
        .map(|&order| {
            let model = model(&reduced, q0, rest, states, &train, rest_states, channels, order);
            (order, errors(&model, states, fields, &test))
        })
        .collect();
    let (order, held_out) = scored.iter().min_by(|a, b| a.1.ao_mean.total_cmp(&b.1.ao_mean)).cloned().unwrap_or((1, Errors::default()));
    let other = scored.iter().find(|(o, _)| *o != order).map_or(f64::NAN, |(_, e)| e.ao_mean);
    let transfer = model(&reduce(rest, fields, &all, spec), q0, rest, states, &all, rest_states, channels, order);
    let captured = transfer_captured(&transfer, rest, fields);
    let variation = {
        let (sum, n) = fields
            .iter()
            .flat_map(|f| f.chunks_exact(channels).zip(rest.chunks_exact(channels)).map(|(a, b)| (a[0] - b[0]).abs() as f64))
            .fold((0.0, 0usize), |(s, n), e| (s + e, n + 1));
        sum / n.max(1) as f64
    };
    let report = TransferReport {
        states: states.len(),
        channels,
        rank: transfer.rank,
        order,
        captured,
        held_out_ao_mean: held_out.ao_mean,
        held_out_ao_p95: held_out.ao_p95,
        held_out_bent_deg: held_out.bent_deg,
        other_order_ao_mean: other,
        ao_variation: variation,
        ..TransferReport::default()
    };
    (transfer, report)
}

/// Fraction of Σ|field − rest|² over all states that the stored basis spans.
fn transfer_captured(t: &TransferData, rest: &[f32], fields: &[Vec<f32>]) -> f64 {
    let (mut kept, mut total) = (0.0f64, 0.0f64);
    for f in fields {
        let d: Vec<f64> = f.iter().zip(rest).map(|(a, b)| (*a - *b) as f64).collect();
        total += d.iter().map(|x| x * x).sum::<f64>();
        let v = d.len() / t.channels;
        for j in 0..t.rank {
            let c: f64 = d.iter().enumerate().map(|(i, x)| x * t.basis[((i % t.channels) * t.rank + j) * v + i / t.channels] as f64).sum();
            kept += c * c;
        }
    }
    if total > 0.0 {
        kept / total
    } else {
        1.0
    }
}

/// The transfer basis of the fields at `use_states` about `rest`: `rank` modes
/// [vertex·channel][rank] and each used state's coordinates in them.
struct Reduced {
    rank: usize,
    basis: Vec<f32>,
    coords: Vec<Vec<f64>>,
}

fn reduce(rest: &[f32], fields: &[Vec<f32>], use_states: &[usize], spec: &TransferSpec) -> Reduced {
    let n = rest.len();
    let m = use_states.len();
    let column = |s: usize| -> Vec<f64> { fields[s].iter().zip(rest).map(|(a, b)| (*a - *b) as f64).collect() };
    let columns: Vec<Vec<f64>> = use_states.par_iter().map(|&s| column(s)).collect();
    // Gram matrix DᵀD (m × m): its eigenpairs give D's right singular vectors.
    let rows: Vec<Vec<f64>> = (0..m).into_par_iter().map(|a| (0..m).map(|b| columns[a].iter().zip(&columns[b]).map(|(x, y)| x * y).sum()).collect()).collect();
    let gram = Mat::<f64>::from_fn(m, m, |a, b| rows[a][b]);
    let total: f64 = (0..m).map(|a| gram[(a, a)]).sum();
    let eig = gram.self_adjoint_eigen(Side::Lower).ok();
    let mut picked: Vec<(f64, Vec<f64>)> = Vec::new(); // (σ, right singular vector)
    if let Some(eig) = &eig {
        let (w, s) = (eig.U(), eig.S());
        let mut sum = 0.0;
        for j in (0..m).rev() {
            let energy = s[j];
            if !(energy > 1e-12 * total) || picked.len() >= spec.max_rank.clamp(1, MAX_RANK) || sum >= (1.0 - spec.energy_tolerance) * total {
                break;
            }
            sum += energy;
            picked.push((energy.sqrt(), (0..m).map(|a| w[(a, j)]).collect()));
        }
    }
    let rank = picked.len().max(1);
    // u_j = D v_j / σ_j; coordinates of state a: σ_j v_j[a].
    let mut basis = vec![0.0f32; n * rank];
    for (j, (sigma, v)) in picked.iter().enumerate() {
        for (i, cell) in basis.chunks_exact_mut(rank).enumerate() {
            cell[j] = (columns.iter().zip(v).map(|(c, w)| c[i] * w).sum::<f64>() / sigma) as f32;
        }
    }
    let coords = (0..m).map(|a| picked.iter().map(|(sigma, v)| sigma * v[a]).chain(std::iter::repeat(0.0)).take(rank).collect()).collect();
    Reduced { rank, basis, coords }
}

/// `XFER` from a reduction of the fields at `use_states`: the map of `order` fitted to
/// their coordinates.
#[allow(clippy::too_many_arguments)]
fn model(
    reduced: &Reduced,
    q0: &[f32],
    rest: &[f32],
    states: &[Vec<f32>],
    use_states: &[usize],
    rest_states: usize,
    channels: usize,
    order: usize,
) -> TransferData {
    let (n, m, rank, basis) = (rest.len(), use_states.len(), reduced.rank, &reduced.basis);
    // Ridge least squares c ≈ W φ on scaled features, rest states weighted up.
    let f = feature_count(q0.len(), order);
    let phis: Vec<Vec<f64>> = use_states.iter().map(|&s| features(&states[s], q0, order)).collect();
    let scale: Vec<f64> =
        (0..f).map(|k| (phis.iter().map(|p| p[k] * p[k]).sum::<f64>() / m.max(1) as f64).sqrt()).map(|s| if s > 0.0 { s } else { 1.0 }).collect();
    let mut a = DMatrix::<f64>::zeros(f, f);
    let mut b = DMatrix::<f64>::zeros(f, rank);
    for (row, (&s, phi)) in use_states.iter().zip(&phis).enumerate() {
        let weight = if s < rest_states { REST_WEIGHT } else { 1.0 };
        let x = DVector::from_iterator(f, phi.iter().zip(&scale).map(|(p, s)| p / s));
        a += weight * &x * x.transpose();
        b += weight * &x * DVector::from_vec(reduced.coords[row].clone()).transpose();
    }
    let ridge = 1e-6 * a.trace().max(1e-300) / f as f64;
    a += DMatrix::identity(f, f) * ridge;
    let solved = a.cholesky().map(|c| c.solve(&b)).unwrap_or_else(|| DMatrix::zeros(f, rank));
    let map: Vec<f32> = (0..rank).flat_map(|j| (0..f).map(move |k| (j, k))).map(|(j, k)| (solved[(k, j)] / scale[k]) as f32).collect();
    // As `XFER` stores it: [channel][mode][vertex], so AO alone reads one block and
    // each mode's column is a contiguous multiply-add over vertices.
    let v = n / channels;
    let planar_rest = (0..channels).flat_map(|k| (0..v).map(move |i| rest[i * channels + k])).collect();
    let planar_basis =
        (0..channels).flat_map(|k| (0..rank).flat_map(move |j| (0..v).map(move |i| (i, k, j)))).map(|(i, k, j)| basis[(i * channels + k) * rank + j]).collect();
    TransferData { channels, rank, order, q0: q0.to_vec(), rest: planar_rest, basis: planar_basis, map }
}

#[derive(Clone, Copy, Debug, Default)]
struct Errors {
    ao_mean: f64,
    ao_p95: f64,
    bent_deg: f64,
}

/// AO and bent-normal errors of `model` on the `test` states against their ray casts.
fn errors(model: &TransferData, states: &[Vec<f32>], fields: &[Vec<f32>], test: &[usize]) -> Errors {
    let ch = model.channels;
    let mut ao: Vec<f64> = Vec::new();
    let (mut angle, mut angles) = (0.0f64, 0usize);
    for &s in test {
        let predicted = model.evaluate(&states[s]);
        for (p, t) in predicted.chunks_exact(ch).zip(fields[s].chunks_exact(ch)) {
            ao.push((p[0] - t[0]).abs() as f64);
            if ch == 4 {
                let dot: f32 = p[1..].iter().zip(&t[1..]).map(|(a, b)| a * b).sum();
                let (np, nt) = (p[1..].iter().map(|x| x * x).sum::<f32>(), t[1..].iter().map(|x| x * x).sum::<f32>());
                if np > 0.0 && nt > 0.0 {
                    angle += (dot / (np * nt).sqrt()).clamp(-1.0, 1.0).acos().to_degrees() as f64;
                    angles += 1;
                }
            }
        }
    }
    if ao.is_empty() {
        return Errors { ao_mean: f64::NAN, ao_p95: f64::NAN, bent_deg: f64::NAN };
    }
    ao.sort_by(f64::total_cmp);
    Errors { ao_mean: ao.iter().sum::<f64>() / ao.len() as f64, ao_p95: ao[(ao.len() * 95 / 100).min(ao.len() - 1)], bent_deg: angle / angles.max(1) as f64 }
}
