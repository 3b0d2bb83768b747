//! Where playback error comes from. Each frame's error splits exactly (Pythagoras in
//! the mass metric) into the part no reduced state can reach, the truth's distance from
//! the basis's span, and the in-span rest, charged to what the player was doing at that
//! frame: the IRF of a hit, a continuation IRF, or rest. For a single hit the hit's own
//! IRF is also read open loop (its stored samples, no blend, no lookup) against the
//! truth over the frames the player spent in it: what the library holds next to what
//! the player made of it.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};
use quaver::Portrait;

use super::playback::play;
use super::script::Regime;
use super::truth::Truth;
use crate::error::{Error, Result};

/// One script's error, as squared mass-weighted sums over its frames (kg·m²).
#[derive(Clone, Debug, Default)]
pub struct Split {
    pub regime: Option<Regime>,
    /// The truth's distance from the span of the basis.
    pub basis: f64,
    /// In-span error while an excitation's IRF plays, a continuation plays, at rest.
    pub hit: f64,
    pub continuation: f64,
    pub rest: f64,
    /// The motion (the relative error's denominator).
    pub motion: f64,
    /// Single hits: (own IRF's stored samples, the player) in-span error over the
    /// frames of the hit's IRF that fall on a stored sample.
    pub own_irf: Option<(f64, f64)>,
}

impl Split {
    /// Relative error of one part: √(part / motion).
    pub fn relative(&self, part: f64) -> f64 {
        (part / self.motion.max(1e-300)).sqrt()
    }

    pub fn total(&self) -> f64 {
        self.basis + self.hit + self.continuation + self.rest
    }

    fn add(&mut self, other: &Split) {
        self.basis += other.basis;
        self.hit += other.hit;
        self.continuation += other.continuation;
        self.rest += other.rest;
        self.motion += other.motion;
        self.own_irf = match (self.own_irf, other.own_irf) {
            (Some(a), Some(b)) => Some((a.0 + b.0, a.1 + b.1)),
            (a, b) => a.or(b),
        };
    }
}

/// The render basis as columns (one position offset per vertex per mode), read back
/// through the player's reconstruction, and its mass-metric Gram matrix factored.
struct Span {
    origin: Vec<DVec3>,
    modes: Vec<Vec<DVec3>>,
    weights: Vec<f64>,
    gram: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

impl Span {
    fn new(portrait: &Portrait<'_>, weights: &[f64]) -> Result<Span> {
        let (r, n) = (portrait.reduced_dim(), portrait.meta().vertex_count);
        let positions = |q: &[f32]| -> Result<Vec<DVec3>> {
            let mut xyz = vec![0.0f32; 3 * n as usize];
            quaver::reconstruct(portrait, q, 0, n, &mut xyz).map_err(|s| Error::player("positions", s))?;
            Ok(xyz.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect())
        };
        let origin = positions(&vec![0.0; r])?;
        let mut modes = Vec::with_capacity(r);
        for i in 0..r {
            let mut q = vec![0.0f32; r];
            q[i] = 1.0;
            modes.push(positions(&q)?.iter().zip(&origin).map(|(a, b)| *a - *b).collect::<Vec<_>>());
        }
        let gram = DMatrix::from_fn(r, r, |i, j| modes[i].iter().zip(&modes[j]).zip(weights).map(|((a, b), w)| w * a.dot(*b)).sum());
        let gram = gram.cholesky().ok_or_else(|| Error::Mismatch("the portrait's basis is rank-deficient in the mass metric".into()))?;
        Ok(Span { origin, modes, weights: weights.to_vec(), gram })
    }

    /// The best in-span state q* of `p` (mass-weighted least squares) and the squared
    /// distance of `p` from the span.
    fn project(&self, p: &[DVec3]) -> (DVector<f64>, f64) {
        let b = DVector::from_iterator(
            self.modes.len(),
            self.modes.iter().map(|m| m.iter().zip(p).zip(&self.origin).zip(&self.weights).map(|(((u, x), o), w)| w * u.dot(*x - *o)).sum::<f64>()),
        );
        let q = self.gram.solve(&b);
        let residual = p
            .iter()
            .enumerate()
            .map(|(v, x)| {
                let fit = self.origin[v] + self.modes.iter().zip(q.iter()).map(|(m, c)| m[v] * *c).sum::<DVec3>();
                self.weights[v] * (*x - fit).length_squared()
            })
            .sum();
        (q, residual)
    }

    /// ‖U (q − q*)‖² in the mass metric.
    fn in_span(&self, q: &[f32], best: &DVector<f64>) -> f64 {
        let d = DVector::from_iterator(best.len(), q.iter().zip(best.iter()).map(|(a, b)| *a as f64 - b));
        let l = self.gram.l();
        (l.transpose() * d).norm_squared()
    }
}

/// The split of every script of `truth` played through the portrait.
pub fn split(truth: &Truth, portrait_bytes: &[u8]) -> Result<Vec<Split>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let span = Span::new(&portrait, &truth.weights)?;
    let (r, excitations) = (portrait.reduced_dim(), portrait.meta().excitation_count);
    let sample_dt = portrait.meta().sample_dt_s as f64;
    let mut out = Vec::with_capacity(truth.scripts.len());
    for (script, frames) in truth.scripts.iter().zip(&truth.frames) {
        let mut s = Split { regime: Some(script.regime), ..Split::default() };
        let mut own = (0.0, 0.0);
        let mut first_irf = None;
        let mut stored = vec![0.0f32; r];
        play(portrait, script, truth.frame_dt_s as f32, |f, player| {
            let (best, residual) = span.project(&frames[f]);
            let err = span.in_span(player.reduced_state(), &best);
            s.basis += residual;
            s.motion += frames[f].iter().zip(&truth.render_rest).zip(&truth.weights).map(|((x, o), w)| w * (*x - *o).length_squared()).sum::<f64>();
            let state = player.state();
            let entry = state.irf().and_then(|j| portrait.irf(j)).map(|irf| irf.entry);
            match entry {
                None => s.rest += err,
                Some(e) if e < excitations => s.hit += err,
                Some(_) => s.continuation += err,
            }
            if script.regime == Regime::Single {
                let j = state.irf();
                if first_irf.is_none() && entry.is_some_and(|e| e < excitations) {
                    first_irf = j;
                }
                let at = state.local_time_s() as f64 / sample_dt;
                let sample = at.round();
                if j.is_some() && j == first_irf && (at - sample).abs() < 1e-3 && portrait.sample(j.unwrap_or(0), sample as u32, false, &mut stored) {
                    own.0 += span.in_span(&stored, &best);
                    own.1 += err;
                }
            }
            Ok(())
        })?;
        if script.regime == Regime::Single {
            s.own_irf = Some(own);
        }
        out.push(s);
    }
    Ok(out)
}

/// The split as Markdown: per regime, each part as a relative error and as a share of
/// the squared error.
pub fn markdown(splits: &[Split]) -> String {
    use std::fmt::Write;
    let mut s = String::from(
        "| regime | rel. error | basis (truth outside span U) | while a hit's IRF plays | while continuations play | at rest |\n| --- | --- | --- | --- | --- | --- |\n",
    );
    let mut single_own = None;
    for regime in Regime::ALL {
        let mut sum = Split::default();
        splits.iter().filter(|x| x.regime == Some(regime)).for_each(|x| sum.add(x));
        if sum.motion == 0.0 {
            continue;
        }
        let total = sum.total().max(1e-300);
        let cell = |part: f64| format!("{:.1}% ({:.0}%)", 100.0 * sum.relative(part), 100.0 * part / total);
        let _ = writeln!(
            s,
            "| {} | {:.1}% | {} | {} | {} | {} |",
            regime.name(),
            100.0 * sum.relative(sum.total()),
            cell(sum.basis),
            cell(sum.hit),
            cell(sum.continuation),
            cell(sum.rest)
        );
        if regime == Regime::Single {
            single_own = sum.own_irf.map(|(own, player)| (sum.relative(own), sum.relative(player)));
        }
    }
    s += "\nEach part is √(its squared error / the motion), with its share of the squared error in brackets; the parts add in squares.\n";
    if let Some((own, player)) = single_own {
        let _ = writeln!(
            s,
            "Single hits, over the frames of the hit's IRF: its stored samples read open loop are {:.1}% off the truth in span, the player {:.1}% (the difference is lookup and blend).",
            100.0 * own,
            100.0 * player
        );
    }
    s
}
