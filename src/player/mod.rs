//! The run-time state machine of one scene instance: excite, advance, reconstruct.
//! It lives in memory the caller provides (`Player::FLOATS_PER_DIM` floats per reduced
//! dimension) and never allocates; every failure leaves the state as it was.

use crate::lookup;
use crate::reconstruct::reconstruct;
use crate::sections::bounds::Reference;
use crate::sections::transport::{exp2, slowest_rate};
use crate::sections::Portrait;
use crate::status::{QvResult, Status};
use crate::surface;

mod matched;

/// Marks "no IRF": the body follows its rest state R_k (plus a decaying mismatch).
const REST: u32 = u32::MAX;

/// At most this many IRF-to-continuation hops per `advance`; a step that would need more
/// (a game paused for many IRF durations) settles the body at rest, so work stays bounded.
pub const MAX_HOPS_PER_ADVANCE: u32 = 16;

/// Time since the last transition stops growing here (e^(−λτ) is long zero by then).
const TAU_CAP_S: f32 = 1.0e6;

/// ln of the smallest normal f32: a mismatch faded by a factor below e^GONE is dropped.
const GONE: f32 = -87.33;

/// A transported mode whose faded mismatch is below this (reduced coordinates, of the
/// order of metres) is dropped: it moves no vertex by anything a frame can show, and
/// adding it would take the products into the subnormal range, where x86 arithmetic
/// is two orders of magnitude slower.
const FADED: f32 = 1.0e-18;

/// Bookkeeping of a player, apart from its float buffers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlayerState {
    force: u32,
    irf: u32,
    tau_s: f32,
    duration_s: f32,
    /// The second IRF of a blend between two baked strengths (`REST` when none), and its
    /// weight: the player follows (1 − w) ξ_irf + w ξ_partner.
    partner: u32,
    partner_weight: f32,
}

impl PlayerState {
    /// At rest under force 0, as after `reset`.
    pub const INITIAL: Self = Self::at(0, REST, 0.0);

    const fn at(force: u32, irf: u32, duration_s: f32) -> Self {
        Self { force, irf, tau_s: 0.0, duration_s, partner: REST, partner_weight: 0.0 }
    }

    /// The force currently applied.
    pub fn force(&self) -> u32 {
        self.force
    }

    /// The IRF being played, or `None` at rest.
    pub fn irf(&self) -> Option<u32> {
        (self.irf != REST).then_some(self.irf)
    }

    /// Seconds since the current IRF (or rest) began.
    pub fn local_time_s(&self) -> f32 {
        self.tau_s
    }

    /// The IRF blended with `irf` after a hit between two baked strengths, and its weight.
    pub fn partner(&self) -> Option<(u32, f32)> {
        (self.partner != REST).then_some((self.partner, self.partner_weight))
    }

    /// The stored state bounds are measured from: the rest state, or the IRF's sample
    /// nearest the local time.
    pub(crate) fn reference(&self, portrait: &Portrait<'_>) -> QvResult<Reference> {
        if self.irf == REST {
            return Ok(Reference::Rest(self.force));
        }
        let irf = portrait.irf(self.irf).ok_or(Status::QV_ERROR_MALFORMED)?;
        let nearest = libm::roundf(self.tau_s / portrait.meta().sample_dt_s).max(0.0) as u32; // `as` saturates
        Ok(Reference::Sample { irf: self.irf, sample: nearest.min(irf.sample_count.saturating_sub(1)) })
    }
}

/// How `excite_at` plays a strength between the baked ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Blend {
    /// The IRF at the nearest baked strength alone (a palette snap).
    Nearest,
    /// The two neighbouring baked strengths' IRFs, weighted linearly in strength.
    Linear,
    /// The IRF at the nearest baked strength, plus the rest of the impulse, (s/s_l − 1)
    /// times that IRF's own velocity jump, as a mismatch carried like any other (needs
    /// `TVEL`; without it, as `Nearest`).
    Extrapolated,
    /// Matched on the state after the impulse (`excite_scaled`): candidates are, at each
    /// of the baked strengths s_k nearest the request s, the IRF whose start is nearest the
    /// current state x and the one nearest x shifted by the impulse it would miss,
    /// (s − s_k) J in velocity (J the velocity jump of a unit impulse). Of every candidate
    /// alone and every pair blended with the weight that brings (1 − w)(a + s_a J) +
    /// w (b + s_b J) nearest x + s J, the one nearest, with a pair charged for the distance
    /// between its two (`BLEND_CURVATURE`); the mismatch is then taken after the impulses
    /// too, so the strength the played IRFs miss rides on it. Needs `TVEL`; without it, as
    /// `Linear`.
    Matched,
}

/// A player over a portrait and a caller-owned float buffer.
pub struct Player<'p, 'b> {
    portrait: Portrait<'p>,
    state: PlayerState,
    buffer: &'b mut [f32],
}

impl<'p, 'b> Player<'p, 'b> {
    /// Floats of buffer a player needs per reduced dimension: the mismatch δ (2r), the
    /// current state (2r), interpolation scratch (4r) and the blend partner's state (2r).
    pub const FLOATS_PER_DIM: usize = 10;

    /// Buffer length, in floats, that `new` needs for this portrait.
    pub fn buffer_len(portrait: &Portrait<'_>) -> usize {
        Self::FLOATS_PER_DIM * portrait.reduced_dim()
    }

    /// A player at rest under force 0. Fails with `BUFFER_TOO_SMALL` for a short buffer.
    pub fn new(portrait: Portrait<'p>, buffer: &'b mut [f32]) -> QvResult<Self> {
        let mut player = Self::resume(portrait, PlayerState::INITIAL, buffer)?;
        player.reset()?;
        Ok(player)
    }

    /// Rebuilds a player from its parts (the C ABI keeps them in the caller's memory).
    /// The buffer must be the one the state was produced with.
    pub fn resume(portrait: Portrait<'p>, state: PlayerState, buffer: &'b mut [f32]) -> QvResult<Self> {
        let need = Self::buffer_len(&portrait);
        let buffer = buffer.get_mut(..need).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
        Ok(Self { portrait, state, buffer })
    }

    pub fn state(&self) -> PlayerState {
        self.state
    }

    pub fn portrait(&self) -> &Portrait<'p> {
        &self.portrait
    }

    /// Back to rest under force 0, no mismatch.
    pub fn reset(&mut self) -> QvResult<()> {
        self.state = PlayerState::INITIAL;
        self.buffer.fill(0.0);
        self.refresh()
    }

    /// Reduced coordinates q of the current state.
    pub fn reduced_state(&self) -> &[f32] {
        let r = self.portrait.reduced_dim();
        self.buffer.get(2 * r..3 * r).unwrap_or(&[])
    }

    /// Reduced velocities q̇ of the current state.
    pub fn reduced_velocity(&self) -> &[f32] {
        let r = self.portrait.reduced_dim();
        self.buffer.get(3 * r..4 * r).unwrap_or(&[])
    }

    /// True while the body follows its rest state (nothing playing).
    pub fn is_at_rest(&self) -> bool {
        self.state.irf == REST
    }

    /// Applies excitation `index`: plays its IRF whose start state is nearest the current
    /// state, plus the mismatch to that start (carried by the linear dynamics of `LTRN`
    /// when stored, faded at rate λ). An entry baked beside neighbours (the other
    /// strengths of its family, `STRN`, or the other weights of the mix it ends or lies
    /// on, `MIXW`) weighs their IRFs too, as `excite_scaled` at its own strength or
    /// `excite_mix` at its own weight do (`Blend::Matched`): from rest that is its own
    /// IRF; on a moving body a neighbour's start, shifted by the difference of the two
    /// impulses, is often nearer than any of its own.
    pub fn excite(&mut self, index: u32) -> QvResult<()> {
        self.portrait.excitation(index).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        match matched::neighbours(&self.portrait, index)? {
            matched::Neighbours::Strengths(level) => self.excite_at(index, level, Blend::Matched),
            matched::Neighbours::Mix(a, b, weight) => self.excite_mix_at(a, b, weight, Blend::Matched),
            matched::Neighbours::Alone => self.excite_own(index),
        }
    }

    /// Applies excitation `index` from its own IRFs alone, whatever is baked beside it:
    /// `excite` of an entry without neighbours (the baker's evaluation compares the two).
    pub fn excite_own(&mut self, index: u32) -> QvResult<()> {
        let ex = self.portrait.excitation(index).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        self.enter_nearest(index, ex.force)?;
        self.refresh()
    }

    /// Plays a game's contact: an impulse (N·s) at a point (m), both in the portrait's
    /// frame, as `crate::hit::choose` picks it (`excite`, `excite_scaled` or
    /// `excite_mix`), and says what it played. Unchanged on error (`NOT_FOUND`: no
    /// excitation reaches the point along that direction).
    pub fn hit(&mut self, point: [f32; 3], impulse: [f32; 3]) -> QvResult<crate::hit::Chosen> {
        let chosen = crate::hit::choose(&self.portrait, point, impulse)?;
        match chosen.choice {
            crate::hit::Choice::Excite { excitation, .. } => self.excite(excitation)?,
            crate::hit::Choice::Scaled { excitation, strength } => self.excite_scaled(excitation, strength)?,
            crate::hit::Choice::Mix { a, b, weight } => self.excite_mix(a, b, weight)?,
        }
        Ok(chosen)
    }

    /// Advances time by `dt_s` seconds (any finite dt ≥ 0, also far from the bake's dt).
    pub fn advance(&mut self, dt_s: f32) -> QvResult<()> {
        if !dt_s.is_finite() {
            return Err(Status::QV_ERROR_NOT_FINITE);
        }
        if dt_s < 0.0 {
            return Err(Status::QV_ERROR_OUT_OF_RANGE);
        }
        let saved = self.state;
        let result = self.advance_unchecked(dt_s);
        if result.is_err() {
            // Only reachable on bytes that `Portrait::open` did not accept.
            self.state = saved;
        }
        result
    }

    fn advance_unchecked(&mut self, dt_s: f32) -> QvResult<()> {
        self.state.tau_s += dt_s;
        let mut hops = 0;
        while self.state.irf != REST && self.state.tau_s >= self.state.duration_s {
            if hops == MAX_HOPS_PER_ADVANCE {
                self.settle();
                break;
            }
            hops += 1;
            // The state at the end of this IRF decides what plays next.
            let tau_left = self.state.tau_s - self.state.duration_s;
            self.state.tau_s = self.state.duration_s;
            self.refresh()?;
            self.continue_from_current()?;
            self.state.tau_s = tau_left;
        }
        if self.state.irf == REST {
            self.state.tau_s = self.state.tau_s.min(TAU_CAP_S);
        }
        self.refresh()
    }

    /// The current IRF ended: pick the nearest continuation of the current force, or
    /// come to rest when close enough to R_k, when the force has no continuations, or
    /// when R_k is nearer than every continuation's start (rest is one more candidate
    /// of the lookup: the walks stop their chains near rest, so a state that small is
    /// closer to rest than to any recorded motion).
    fn continue_from_current(&mut self) -> QvResult<()> {
        let force = self.state.force;
        let (_, count) = self.portrait.continuations(force).ok_or(Status::QV_ERROR_MALFORMED)?;
        let rest = self.rest_distance()?;
        if count == 0 || rest <= self.portrait.meta().rest_tolerance {
            return self.enter_rest();
        }
        let entry = self.portrait.meta().excitation_count.checked_add(force).ok_or(Status::QV_ERROR_MALFORMED)?;
        let (j, d2) = self.nearest(entry)?;
        if rest * rest <= d2 {
            return self.enter_rest();
        }
        self.enter(j, force)
    }

    fn rest_distance(&self) -> QvResult<f32> {
        let r = self.portrait.reduced_dim();
        let rest = self.portrait.force_rest(self.state.force).ok_or(Status::QV_ERROR_MALFORMED)?;
        let current = self.current();
        let (q, v) = current.split_at(r.min(current.len()));
        let dq: f32 = q.iter().zip(rest).map(|(a, b)| (a - b) * (a - b)).sum();
        let dv: f32 = v.iter().map(|a| a * a).sum();
        let tau_c = self.portrait.meta().tau_c_s;
        Ok(libm::sqrtf(dq + tau_c * tau_c * dv))
    }

    /// Starts the IRF of palette entry `entry` (an excitation, or E + force) nearest
    /// the current state.
    fn enter_nearest(&mut self, entry: u32, force: u32) -> QvResult<()> {
        let (j, _) = self.nearest(entry)?;
        self.enter(j, force)
    }

    /// The IRF of palette entry `entry` whose start is nearest the current state, and
    /// its squared distance.
    fn nearest(&self, entry: u32) -> QvResult<(u32, f32)> {
        let (first, _) = self.portrait.entry_irfs(entry).ok_or(Status::QV_ERROR_MALFORMED)?;
        let (offset, d2, _) = lookup::nearest_in(&self.portrait, entry, self.current()).ok_or(Status::QV_ERROR_MALFORMED)?;
        Ok((first.checked_add(offset).ok_or(Status::QV_ERROR_MALFORMED)?, d2))
    }

    /// Starts IRF `j` under `force`, keeping the mismatch of the current state to its
    /// start (see `refresh`).
    fn enter(&mut self, j: u32, force: u32) -> QvResult<()> {
        self.enter_blend(j, REST, 0.0, force)?;
        self.mismatch_to_modal()
    }

    /// Starts (1 − w) ξ_j + w ξ_partner (ξ_j alone when `partner` is `REST`), keeping
    /// the mismatch of the current state to the blended start (in state coordinates:
    /// `mismatch_to_modal` follows). The blend lasts as long as the shorter IRF; its end
    /// state then picks a continuation like any other.
    fn enter_blend(&mut self, j: u32, partner: u32, w: f32, force: u32) -> QvResult<()> {
        let portrait = self.portrait;
        let malformed = Status::QV_ERROR_MALFORMED;
        let r = portrait.reduced_dim();
        let (delta, rest) = self.buffer.split_at_mut(2 * r);
        let current = rest.get(..2 * r).ok_or(malformed)?;
        let duration = |j: u32| portrait.irf(j).map(|irf| irf.sample_count.saturating_sub(1) as f32 * portrait.meta().sample_dt_s);
        let start = portrait.start_states(j, 1).ok_or(malformed)?;
        let mut duration_s = duration(j).ok_or(malformed)?;
        if partner == REST {
            for ((d, &c), &s) in delta.iter_mut().zip(current).zip(start) {
                *d = clamp_mismatch(c - s);
            }
        } else {
            let other = portrait.start_states(partner, 1).ok_or(malformed)?;
            for (((d, &c), &s), &o) in delta.iter_mut().zip(current).zip(start).zip(other) {
                *d = clamp_mismatch(c - ((1.0 - w) * s + w * o));
            }
            duration_s = duration_s.min(duration(partner).ok_or(malformed)?);
        }
        self.state = PlayerState { partner, partner_weight: w, ..PlayerState::at(force, j, duration_s) };
        Ok(())
    }

    /// Follows R_k from now on, keeping the current mismatch to it.
    fn enter_rest(&mut self) -> QvResult<()> {
        let r = self.portrait.reduced_dim();
        let rest = self.portrait.force_rest(self.state.force).ok_or(Status::QV_ERROR_MALFORMED)?;
        let (delta, current) = self.buffer.split_at_mut(2 * r);
        let (dq, dv) = delta.split_at_mut(r);
        let (cq, cv) = current.split_at(r);
        for ((d, &c), &p) in dq.iter_mut().zip(cq).zip(rest) {
            *d = clamp_mismatch(c - p);
        }
        for (d, &c) in dv.iter_mut().zip(cv) {
            *d = clamp_mismatch(c);
        }
        self.state = PlayerState::at(self.state.force, REST, 0.0);
        self.mismatch_to_modal()
    }

    /// Adds `scale` times IRF j's velocity jump (its first q̇ sample less its start q̇)
    /// to the mismatch just taken (before `mismatch_to_modal`).
    fn add_impulse(&mut self, j: u32, scale: f32) -> QvResult<()> {
        let portrait = self.portrait;
        if scale == 0.0 || !(cfg!(feature = "velocities") && portrait.has_velocities()) {
            return self.mismatch_to_modal();
        }
        let r = portrait.reduced_dim();
        let (delta, tail) = self.buffer.split_at_mut(2 * r);
        let jump = tail.get_mut(2 * r..3 * r).ok_or(Status::QV_ERROR_MALFORMED)?;
        velocity_jump(&portrait, j, jump)?;
        for (d, &j) in delta[r..].iter_mut().zip(jump.iter()) {
            *d = clamp_mismatch(*d + scale * j);
        }
        self.mismatch_to_modal()
    }

    /// With the force's linear dynamics stored (`LTRN`), holds the mismatch just taken
    /// as modal coordinates (z, ż) = (Vᵀδq, Vᵀδq̇), which `refresh` transports.
    fn mismatch_to_modal(&mut self) -> QvResult<()> {
        let Some(transport) = self.portrait.transport(self.state.force) else {
            return Ok(());
        };
        let r = self.portrait.reduced_dim();
        let (delta, tail) = self.buffer.split_at_mut(2 * r);
        let scratch = tail.get_mut(2 * r..4 * r).ok_or(Status::QV_ERROR_MALFORMED)?;
        scratch.copy_from_slice(delta);
        let (dq, dv) = scratch.split_at(r);
        let (z, zdot) = delta.split_at_mut(r);
        for i in 0..r {
            let (_, column) = transport.mode(i).ok_or(Status::QV_ERROR_MALFORMED)?;
            z[i] = clamp_mismatch(dot(column, dq));
            zdot[i] = clamp_mismatch(dot(column, dv));
        }
        Ok(())
    }

    /// Snaps to R_k with no mismatch (after `MAX_HOPS_PER_ADVANCE` hops in one step).
    fn settle(&mut self) {
        let r = self.portrait.reduced_dim();
        if let Some(delta) = self.buffer.get_mut(..2 * r) {
            delta.fill(0.0);
        }
        self.state = PlayerState::at(self.state.force, REST, 0.0);
    }

    fn current(&self) -> &[f32] {
        let r = self.portrait.reduced_dim();
        self.buffer.get(2 * r..4 * r).unwrap_or(&[])
    }

    /// current = ξ_j(τ) + δ(τ)·e^(−λτ) (ξ_j blended with its partner's ξ after a scaled
    /// hit), with δ(τ) = δ, or (with `LTRN`) δ carried by the force's linear dynamics.
    /// Buffer layout: δ (2r), current (2r), scratch (4r), partner (2r).
    fn refresh(&mut self) -> QvResult<()> {
        let portrait = self.portrait;
        let r = portrait.reduced_dim();
        let (delta, tail) = self.buffer.split_at_mut(2 * r);
        let (current, tail) = tail.split_at_mut(2 * r);
        let (scratch, other) = tail.split_at_mut(4 * r);
        let (q, v) = current.split_at_mut(r);
        let st = self.state;
        if st.irf == REST {
            let rest = portrait.force_rest(st.force).ok_or(Status::QV_ERROR_MALFORMED)?;
            q.copy_from_slice(rest.get(..r).ok_or(Status::QV_ERROR_MALFORMED)?);
            v.fill(0.0);
        } else {
            interpolate(&portrait, st.irf, st.tau_s, q, v, scratch)?;
            if st.partner != REST {
                let (oq, ov) = other.split_at_mut(r);
                interpolate(&portrait, st.partner, st.tau_s, oq, ov, scratch)?;
                let w = st.partner_weight;
                for (c, &o) in q.iter_mut().chain(v.iter_mut()).zip(other.iter()) {
                    *c = (1.0 - w) * *c + w * o;
                }
            }
        }
        // ln of the fade; below GONE the mismatch is under the smallest normal f32 times
        // its size: nothing left to add, and subnormal arithmetic is slow on x86 (a
        // player at rest keeps τ growing for as long as it rests).
        let decay = -portrait.meta().lambda_per_s * st.tau_s;
        if decay < GONE {
            return Ok(());
        }
        let fade = libm::expf(decay);
        match portrait.transport(st.force) {
            None => {
                for (c, &d) in current.iter_mut().zip(delta.iter()) {
                    *c += d * fade;
                }
            }
            Some(transport) => {
                // current += V · exp(S τ) (z, ż), mode by mode, faded. Every mode's 2 × 2
                // exponential first, into the interpolation scratch (4 floats a mode,
                // zeros where nothing is left): they do not depend on one another, so
                // the transcendental calls overlap instead of waiting on the updates.
                let (z, zdot) = delta.split_at(r);
                for (i, e) in scratch.chunks_exact_mut(4).take(r).enumerate() {
                    let (s, _) = transport.mode(i).ok_or(Status::QV_ERROR_MALFORMED)?;
                    let idle = (z[i] == 0.0 && zdot[i] == 0.0) || slowest_rate(s) * st.tau_s + decay < GONE;
                    e.copy_from_slice(&if idle { [0.0; 4] } else { exp2(s, st.tau_s) });
                }
                for (i, e) in scratch.chunks_exact(4).take(r).enumerate() {
                    let (_, column) = transport.mode(i).ok_or(Status::QV_ERROR_MALFORMED)?;
                    let zi = clamp_mismatch((e[0] * z[i] + e[1] * zdot[i]) * fade);
                    let vi = clamp_mismatch((e[2] * z[i] + e[3] * zdot[i]) * fade);
                    if zi.abs().max(vi.abs()) < FADED {
                        continue;
                    }
                    for ((q, v), &u) in q.iter_mut().zip(v.iter_mut()).zip(column) {
                        *q += u * zi;
                        *v += u * vi;
                    }
                }
            }
        }
        Ok(())
    }

    /// Positions p = p_rest + U q of `count` vertices from `first`, xyz interleaved.
    pub fn positions(&self, first: u32, count: u32, xyz: &mut [f32]) -> QvResult<()> {
        reconstruct(&self.portrait, self.reduced_state(), first, count, xyz)
    }

    /// Unit normals of `count` vertices from `first` (see `surface::normals`);
    /// `positions` are this frame's positions of all vertices, if the caller has them.
    pub fn normals(&self, positions: Option<&[f32]>, first: u32, count: u32, xyz: &mut [f32]) -> QvResult<()> {
        surface::normals(&self.portrait, self.reduced_state(), positions, first, count, xyz)
    }

    /// Radiance transfer of `count` vertices from `first` at the current state (see
    /// `transfer::transfer`): AO, or AO and a unit bent normal, per vertex, or AO alone.
    pub fn transfer(&self, first: u32, count: u32, channels: crate::transfer::Channels, out: &mut [f32]) -> QvResult<()> {
        crate::transfer::transfer(&self.portrait, self.reduced_state(), first, count, channels, out)
    }

    /// The transfer coordinates c at the current state (`rank` floats, for a shader
    /// that reads the transfer basis itself).
    pub fn transfer_coordinates(&self, out: &mut [f32]) -> QvResult<()> {
        let t = crate::transfer::stored(&self.portrait)?;
        let out = out.get_mut(..t.rank as usize).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
        out.copy_from_slice(&crate::transfer::coordinates(&t, self.reduced_state())[..t.rank as usize]);
        Ok(())
    }

    /// A box (min xyz, max xyz) containing every vertex of the current state.
    pub fn bounds(&self) -> QvResult<[f32; 6]> {
        surface::bounds(&self.portrait, self.reduced_state(), self.state.reference(&self.portrait)?)
    }
}

/// ξ_j(τ): q and q̇ of IRF `j` at local time τ, between stored samples. Cubic Hermite
/// when the portrait stores velocities, linear in q (and piecewise-constant q̇) otherwise.
fn interpolate(portrait: &Portrait<'_>, j: u32, tau_s: f32, q: &mut [f32], v: &mut [f32], scratch: &mut [f32]) -> QvResult<()> {
    let malformed = Status::QV_ERROR_MALFORMED;
    let irf = portrait.irf(j).ok_or(malformed)?;
    let r = q.len();
    let h = portrait.meta().sample_dt_s;
    let last = irf.sample_count.checked_sub(2).ok_or(malformed)?;
    let s = (tau_s / h).max(0.0);
    let i = (s as u32).min(last); // `as` saturates: huge τ lands on the last interval
    let u = (s - i as f32).clamp(0.0, 1.0);
    let (q0, rest) = scratch.split_at_mut(r);
    let (q1, rest) = rest.split_at_mut(r);
    let (v0, rest) = rest.split_at_mut(r);
    let v1 = rest.get_mut(..r).ok_or(malformed)?;
    if !(portrait.sample(j, i, false, q0) && portrait.sample(j, i + 1, false, q1)) {
        return Err(malformed);
    }
    if cfg!(feature = "velocities") && portrait.has_velocities() {
        if !(portrait.sample(j, i, true, v0) && portrait.sample(j, i + 1, true, v1)) {
            return Err(malformed);
        }
        let (u2, u3) = (u * u, u * u * u);
        let (h00, h10, h01, h11) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, 3.0 * u2 - 2.0 * u3, u3 - u2);
        let (d00, d10, d01, d11) = ((6.0 * u2 - 6.0 * u) / h, 3.0 * u2 - 4.0 * u + 1.0, (6.0 * u - 6.0 * u2) / h, 3.0 * u2 - 2.0 * u);
        for k in 0..r {
            let (a, b, va, vb) = (q0[k], q1[k], v0[k], v1[k]);
            q[k] = h00 * a + h10 * h * va + h01 * b + h11 * h * vb;
            v[k] = d00 * a + d10 * va + d01 * b + d11 * vb;
        }
    } else {
        for k in 0..r {
            let (a, b) = (q0[k], q1[k]);
            q[k] = a + u * (b - a);
            v[k] = (b - a) / h;
        }
    }
    Ok(())
}

/// IRF `j`'s velocity jump into `out` (r floats): its first q̇ sample less its start q̇.
fn velocity_jump(portrait: &Portrait<'_>, j: u32, out: &mut [f32]) -> QvResult<()> {
    let malformed = Status::QV_ERROR_MALFORMED;
    let r = portrait.reduced_dim();
    let start = portrait.start_states(j, 1).ok_or(malformed)?;
    if !portrait.sample(j, 0, true, out) {
        return Err(malformed);
    }
    for (j, &v0) in out.iter_mut().zip(start.get(r..).ok_or(malformed)?) {
        *j -= v0;
    }
    Ok(())
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Keeps a mismatch finite whatever sequence of calls produced it (repeated impulses
/// with λ = 0 add momentum without bound); far beyond any physical state.
fn clamp_mismatch(x: f32) -> f32 {
    const LIMIT: f32 = 1.0e18;
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-LIMIT, LIMIT)
    }
}
