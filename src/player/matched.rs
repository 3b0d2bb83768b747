//! `Blend::Matched` and its neighbours: a hit at a strength between the baked ones
//! (`excite_scaled`) or a direction between two excitations (`excite_mix`), played from
//! the baked levels nearest the request: one IRF, or the blend of two, whose start after
//! its own impulse is nearest the current state after this one.

use super::{clamp_mismatch, velocity_jump, Blend, Player, REST};
use crate::lookup;
use crate::sections::Portrait;
use crate::status::{QvResult, Status};

/// Most baked strengths (or mix weights) `Blend::Matched` weighs for one hit, those
/// nearest the request: a bound on its work (a lookup a level, one more at each of the
/// nearest two, and the pairs of those candidates).
const MATCHED_LEVELS: usize = 8;

/// `Blend::Matched`'s price of blending two IRFs, per unit of w (1 − w) |g|², g the
/// difference of their states after the impulse: a blend is an interpolation between two
/// trajectories, wrong by the curvature between them (zero for a linear body). Swept on
/// the demo (`quaver eval --scripts 4`; mean error over the snap's, strengths / mixes):
/// 0.03 → 0.55× / 0.64×, 0.1 → 0.55× / 0.61×, 0.25 → 0.63× / 0.58×, 0.5 → 0.69× / 0.57×.
/// Strengths, whose neighbours lie close, want little; the push/flick mix, whose two
/// ends differ entirely, more; 0.1 serves both.
const BLEND_CURVATURE: f32 = 0.1;

impl Player<'_, '_> {
    /// Applies excitation `index` at `strength` times the designer's Δv, from the responses
    /// baked at the strengths of its family (`STRN`) as `Blend::Matched` chooses: the IRF,
    /// or the blend of two, whose start after its own impulse is nearest the current state
    /// after this one (from rest: the two neighbouring strengths' IRFs from rest, weighted
    /// linearly in strength; at a baked strength, that strength's own IRF). A strength
    /// outside the baked range clamps to it (an excitation without a family has the one
    /// strength 1). NaN or infinite: `NOT_FINITE`; negative: `OUT_OF_RANGE`; either way
    /// unchanged.
    pub fn excite_scaled(&mut self, index: u32, strength: f32) -> QvResult<()> {
        self.excite_at(index, strength, Blend::Matched)
    }

    /// `excite_scaled` with a choice of how to use the baked strengths (the baker's
    /// evaluation compares them).
    pub fn excite_at(&mut self, index: u32, strength: f32, blend: Blend) -> QvResult<()> {
        if !strength.is_finite() {
            return Err(Status::QV_ERROR_NOT_FINITE);
        }
        if strength < 0.0 {
            return Err(Status::QV_ERROR_OUT_OF_RANGE);
        }
        let ex = self.portrait.excitation(index).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        let b = self.portrait.bracket(index, strength).ok_or(Status::QV_ERROR_MALFORMED)?;
        let nearest = if b.weight > 0.5 { b.above } else { b.below };
        match blend {
            Blend::Nearest => self.enter_nearest(nearest, ex.force)?,
            Blend::Extrapolated => {
                let (j, _) = self.nearest(nearest)?;
                let (_, baked) = self.portrait.strength_of(nearest).ok_or(Status::QV_ERROR_MALFORMED)?;
                self.enter_blend(j, REST, 0.0, ex.force)?;
                self.add_impulse(j, b.strength / baked - 1.0)?;
            }
            Blend::Linear => self.enter_between(b.below, b.above, b.weight, ex.force)?,
            Blend::Matched => {
                let levels = family_levels(&self.portrait, index, b.strength)?;
                match levels.first() {
                    // J of a unit impulse: the nearest level's jump over its strength.
                    Some(&(_, entry, level)) if self.write_slope(entry, None, 1.0 / level)? => self.enter_matched(&levels, b.strength, ex.force)?,
                    _ => self.enter_between(b.below, b.above, b.weight, ex.force)?,
                }
            }
        }
        self.refresh()
    }

    /// Applies the impulse (1 − w) Δv_a + w Δv_b, between excitations `a` and `b` of the
    /// same force (two directions of a kick, two places of a hit): the blend of the
    /// responses at the two neighbouring weights the pair was baked at (`MIXW`; a and b
    /// themselves are weights 0 and 1), each the IRF nearest the current state, weighted
    /// linearly in w, as `excite_scaled` blends two strengths. `weight` clamps to [0, 1]
    /// (0 plays `excite(a)`, 1 `excite(b)`, a baked weight that level). NaN or infinite:
    /// `NOT_FINITE`; a bad index, or `a` and `b` under different forces: `OUT_OF_RANGE`;
    /// either way unchanged.
    pub fn excite_mix(&mut self, a: u32, b: u32, weight: f32) -> QvResult<()> {
        self.excite_mix_at(a, b, weight, Blend::Matched)
    }

    /// `excite_mix` with a choice of blend: `Matched` (what `excite_mix` plays), else the
    /// linear blend of the two neighbouring baked weights' nearest IRFs.
    pub fn excite_mix_at(&mut self, a: u32, b: u32, weight: f32, blend: Blend) -> QvResult<()> {
        if !weight.is_finite() {
            return Err(Status::QV_ERROR_NOT_FINITE);
        }
        let range = Status::QV_ERROR_OUT_OF_RANGE;
        let (ea, eb) = (self.portrait.excitation(a).ok_or(range)?, self.portrait.excitation(b).ok_or(range)?);
        if ea.force != eb.force {
            return Err(range);
        }
        let weight = weight.clamp(0.0, 1.0);
        // J(w) = J_a + w (J_b − J_a): the slope is the difference of the two ends' jumps.
        if blend == Blend::Matched && self.write_slope(b, Some(a), 1.0)? {
            let levels = mix_levels(&self.portrait, a, b, weight)?;
            self.enter_matched(&levels, weight, ea.force)?;
        } else {
            let bracket = self.portrait.mix_bracket(a, b, weight);
            self.enter_between(bracket.below, bracket.above, bracket.weight, ea.force)?;
        }
        self.refresh()
    }

    /// Writes `scale` (J_plus − J_minus) into the scratch (floats 4r .. 5r), J an entry's
    /// velocity jump (its first IRF's first q̇ sample less its start q̇); false, writing
    /// nothing, without stored velocities.
    fn write_slope(&mut self, plus: u32, minus: Option<u32>, scale: f32) -> QvResult<bool> {
        let portrait = self.portrait;
        if !(cfg!(feature = "velocities") && portrait.has_velocities()) {
            return Ok(false);
        }
        let r = portrait.reduced_dim();
        let first_irf = |entry: u32| portrait.entry_irfs(entry).map(|(first, _)| first).ok_or(Status::QV_ERROR_MALFORMED);
        let (slope, other) = self.buffer.get_mut(4 * r..6 * r).ok_or(Status::QV_ERROR_MALFORMED)?.split_at_mut(r);
        velocity_jump(&portrait, first_irf(plus)?, slope)?;
        if let Some(minus) = minus {
            velocity_jump(&portrait, first_irf(minus)?, other)?;
            slope.iter_mut().zip(other.iter()).for_each(|(j, &o)| *j -= o);
        }
        slope.iter_mut().for_each(|j| *j *= scale);
        Ok(true)
    }

    /// Starts the blend (1 − w) · below + w · above of two palette entries' IRFs nearest
    /// the current state (`excite_scaled`'s strengths, `excite_mix`'s weights), the
    /// heavier side as the IRF proper (bounds and the state report it); one entry alone
    /// when the weight leaves nothing to the other or both are one entry.
    fn enter_between(&mut self, below: u32, above: u32, weight: f32, force: u32) -> QvResult<()> {
        let (heavy, light, w) = if weight > 0.5 { (above, below, 1.0 - weight) } else { (below, above, weight) };
        if w == 0.0 || heavy == light {
            return self.enter_nearest(heavy, force);
        }
        let (ja, _) = self.nearest(heavy)?;
        let (jb, _) = self.nearest(light)?;
        self.enter_blend(ja, jb, w, force)?;
        self.mismatch_to_modal()
    }

    /// `Blend::Matched` (see there) over `levels`, palette entries of one force baked at
    /// parameters p (strengths, or mix weights) around `request`, nearest first, whose
    /// impulses' velocity jumps are affine in p with the slope J in the scratch (floats
    /// 4r .. 5r; `write_slope`).
    fn enter_matched(&mut self, levels: &Levels, request: f32, force: u32) -> QvResult<()> {
        let malformed = Status::QV_ERROR_MALFORMED;
        let portrait = self.portrait;
        let r = portrait.reduced_dim();
        // Scratch: J (r), then the shifted query (2r).
        let (current, tail) = self.buffer.get_mut(2 * r..).ok_or(malformed)?.split_at_mut(2 * r);
        let (jump, query) = tail.get_mut(..3 * r).ok_or(malformed)?.split_at_mut(r);
        // Per level, the IRF nearest the current state before the impulse and the one
        // nearest it after (the velocity shifted by (p − p_k) J): at most two candidates.
        let mut candidates = [(0u32, 0.0f32); 2 * MATCHED_LEVELS];
        let mut count = 0;
        for (n, &(_, entry, level)) in levels.iter().enumerate() {
            let (first, _) = portrait.entry_irfs(entry).ok_or(malformed)?;
            query.copy_from_slice(current);
            for (v, &j) in query[r..].iter_mut().zip(jump.iter()) {
                *v += (request - level) * j;
            }
            for x in [&*query, &*current].into_iter().take(if n < 2 { 2 } else { 1 }) {
                let (offset, _, _) = lookup::nearest_in(&portrait, entry, x).ok_or(malformed)?;
                let irf = first.checked_add(offset).ok_or(malformed)?;
                if !candidates[..count].iter().any(|&(c, _)| c == irf) {
                    candidates[count] = (irf, level);
                    count += 1;
                }
            }
        }
        // The cheapest single or pair: (cost, IRF, partner, partner's weight), from the
        // Gram matrix of the candidates' differences e = x + s J − (a + s_a J).
        let metric = Metric { r, tau_c2: portrait.meta().tau_c_s * portrait.meta().tau_c_s, current, jump, request };
        let mut own = [0.0f32; 2 * MATCHED_LEVELS];
        let mut best = (f32::INFINITY, REST, REST, 0.0f32);
        for (i, &(a, sa)) in candidates[..count].iter().enumerate() {
            let start = portrait.start_states(a, 1).ok_or(malformed)?;
            own[i] = metric.dot((start, sa), (start, sa));
            if own[i] < best.0 {
                best = (own[i], a, REST, 0.0);
            }
        }
        for (i, &(a, sa)) in candidates[..count].iter().enumerate() {
            let start_a = portrait.start_states(a, 1).ok_or(malformed)?;
            for (k, &(b, sb)) in candidates[..count].iter().enumerate().skip(i + 1) {
                let cross = metric.dot((start_a, sa), (portrait.start_states(b, 1).ok_or(malformed)?, sb));
                // g = e_a − e_b: the weight w of b nearest brings e_a − w g nearest zero.
                let (eg, gg) = (own[i] - cross, own[i] - 2.0 * cross + own[k]);
                if !(gg > 0.0) {
                    continue;
                }
                let w = (eg / gg).clamp(0.0, 1.0);
                let cost = own[i] - 2.0 * w * eg + w * w * gg + BLEND_CURVATURE * w * (1.0 - w) * gg;
                if cost < best.0 && w > 0.0 && w < 1.0 {
                    best = if w > 0.5 { (cost, b, a, 1.0 - w) } else { (cost, a, b, w) };
                }
            }
        }
        if best.1 == REST {
            return Err(malformed);
        }
        // The mismatch is taken after the impulses, as the choice was: the request the
        // played IRFs miss, s − ((1 − w) s_a + w s_b), rides on it as a velocity (J is
        // still in the scratch, which `enter_blend` leaves alone).
        let level = |j: u32| candidates[..count].iter().find(|c| c.0 == j).map_or(request, |c| c.1);
        let missed = request - (1.0 - best.3) * level(best.1) - if best.2 == REST { 0.0 } else { best.3 * level(best.2) };
        self.enter_blend(best.1, best.2, best.3, force)?;
        let (delta, tail) = self.buffer.split_at_mut(2 * r);
        for (d, &j) in delta.get_mut(r..).unwrap_or(&mut []).iter_mut().zip(tail.get(2 * r..3 * r).ok_or(malformed)?) {
            *d = clamp_mismatch(*d + missed * j);
        }
        self.mismatch_to_modal()
    }
}

/// What `excite` of an entry weighs besides the entry's own IRFs.
pub(super) enum Neighbours {
    /// Nothing baked beside it: its own IRFs alone.
    Alone,
    /// Other strengths of its family; the entry's own strength.
    Strengths(f32),
    /// Other weights of a mix (a, b): the entry is a, b or the level at weight w of b.
    Mix(u32, u32, f32),
}

/// The neighbours of entry `index` (a valid index): its family's other strengths where it
/// has some, else the mix it lies on or ends (the first such pair in palette order).
pub(super) fn neighbours(portrait: &Portrait<'_>, index: u32) -> QvResult<Neighbours> {
    let malformed = Status::QV_ERROR_MALFORMED;
    let count = portrait.meta().excitation_count;
    let (family, strength) = portrait.strength_of(index).ok_or(malformed)?;
    for x in (0..count).filter(|&x| x != index) {
        if portrait.strength_of(x).ok_or(malformed)?.0 == family {
            return Ok(Neighbours::Strengths(strength));
        }
    }
    if let Some((a, b, w)) = portrait.mix_of(index) {
        return Ok(Neighbours::Mix(a, b, w));
    }
    for x in 0..count {
        match portrait.mix_of(x) {
            Some((a, b, _)) if a == index => return Ok(Neighbours::Mix(a, b, 0.0)),
            Some((a, b, _)) if b == index => return Ok(Neighbours::Mix(a, b, 1.0)),
            _ => {}
        }
    }
    Ok(Neighbours::Alone)
}

/// The baked strengths of `index`'s family nearest `strength` in ratio (at most
/// `MATCHED_LEVELS`), as (ln-ratio distance, entry, strength), nearest first.
fn family_levels(portrait: &Portrait<'_>, index: u32, strength: f32) -> QvResult<Levels> {
    let malformed = Status::QV_ERROR_MALFORMED;
    let (family, _) = portrait.strength_of(index).ok_or(malformed)?;
    let mut levels = Levels::default();
    for x in 0..portrait.meta().excitation_count {
        let (f, s) = portrait.strength_of(x).ok_or(malformed)?;
        if f == family {
            levels.keep((libm::fabsf(libm::logf(s / strength)), x, s));
        }
    }
    Ok(levels)
}

/// The `MATCHED_LEVELS` nearest of the levels offered, nearest first (a tie keeps the
/// one offered first).
#[derive(Default)]
struct Levels {
    items: [(f32, u32, f32); MATCHED_LEVELS],
    len: usize,
}

impl Levels {
    fn keep(&mut self, level: (f32, u32, f32)) {
        let at = self.items[..self.len].iter().position(|l| l.0 > level.0).unwrap_or(self.len);
        if at == MATCHED_LEVELS {
            return;
        }
        let end = self.len.min(MATCHED_LEVELS - 1);
        self.items.copy_within(at..end, at + 1);
        self.items[at] = level;
        self.len = (self.len + 1).min(MATCHED_LEVELS);
    }
}

impl core::ops::Deref for Levels {
    type Target = [(f32, u32, f32)];
    fn deref(&self) -> &Self::Target {
        &self.items[..self.len]
    }
}

/// The baked weights of the mix pair (a, b) nearest `weight` (a at 0, b at 1, and its
/// `MIXW` levels), as (distance, entry, weight), nearest first.
fn mix_levels(portrait: &Portrait<'_>, a: u32, b: u32, weight: f32) -> QvResult<Levels> {
    let mut levels = Levels::default();
    levels.keep((weight, a, 0.0));
    levels.keep((1.0 - weight, b, 1.0));
    for x in 0..portrait.meta().excitation_count {
        let w = match portrait.mix_of(x) {
            Some((c, d, w)) if (c, d) == (a, b) => w,
            Some((c, d, w)) if (c, d) == (b, a) => 1.0 - w,
            _ => continue,
        };
        levels.keep((libm::fabsf(w - weight), x, w));
    }
    Ok(levels)
}

/// Distances of `Blend::Matched`, in the lookup's metric |Δq|² + τ_c² |Δq̇|², between the
/// current state after an impulse of parameter `request` (x + s J) and blends of IRFs' starts after
/// theirs (a + s_a J).
struct Metric<'a> {
    r: usize,
    tau_c2: f32,
    current: &'a [f32],
    jump: &'a [f32],
    request: f32,
}

impl Metric<'_> {
    /// ⟨e_a, e_b⟩ in the metric, e_a = x + s J − (a + s_a J) for start a baked at s_a.
    fn dot(&self, (a, sa): (&[f32], f32), (b, sb): (&[f32], f32)) -> f32 {
        let r = self.r;
        let (Some((xq, xv)), Some((aq, av)), Some((bq, bv))) = (split(self.current, r), split(a, r), split(b, r)) else {
            return f32::NAN;
        };
        let positions: f32 = xq.iter().zip(aq).zip(bq).map(|((&x, &a), &b)| (x - a) * (x - b)).sum();
        let (ca, cb) = (self.request - sa, self.request - sb);
        let velocities: f32 = xv.iter().zip(self.jump).zip(av.iter().zip(bv)).map(|((&x, &j), (&a, &b))| (x + ca * j - a) * (x + cb * j - b)).sum();
        positions + self.tau_c2 * velocities
    }
}

/// A state's (q, q̇), each r long; `None` when shorter.
fn split(state: &[f32], r: usize) -> Option<(&[f32], &[f32])> {
    let state = state.get(..2 * r)?;
    Some(state.split_at(r))
}
