//! What plays a game's contact: a point and an impulse in the portrait's frame choose a
//! palette entry and its strength, or a mix of two, from where each excitation lands
//! (`HITS`). Pure: `Player::hit` plays the choice.
//!
//! Only the declared excitations are candidates (strength and mix levels are reached
//! through `excite_scaled` and `excite_mix`). One reaches the point when it lies within
//! `REACH` times its radius of its center, and the impulse's direction when that is
//! within `MAX_ANGLE` of its own. Of those, the best aligned plays (the nearest on a tie)
//! at the strength of the impulse along its direction over its momentum: exactly its
//! own baked strength (within `SAME_STRENGTH`) plays `excite`, any other
//! `excite_scaled`. A pair with baked mix levels (`MIXW`) both of whose ends reach the
//! point plays `excite_mix` at the weight whose impulse (1 − w) P_a + w P_b points
//! most nearly along the hit's, when that is strictly between the ends and better
//! aligned than either alone.

use glam::Vec3;

use crate::portrait::Portrait;
use crate::sections::hits::Landing;
use crate::status::{QvResult, Status};

/// A point reaches an excitation within this many of its radii from its center.
pub const REACH: f32 = 1.25;

/// Cosine of the largest angle between a hit's impulse and an excitation's direction.
pub const MIN_COSINE: f32 = 0.5;

/// Relative difference under which a hit's strength is its excitation's own.
pub const SAME_STRENGTH: f32 = 1e-4;

/// What a hit plays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Choice {
    /// `excite(excitation)`: the hit is the excitation at its baked strength.
    Excite { excitation: u32, strength: f32 },
    /// `excite_scaled(excitation, strength)`.
    Scaled { excitation: u32, strength: f32 },
    /// `excite_mix(a, b, weight)`.
    Mix { a: u32, b: u32, weight: f32 },
}

/// A choice and how well it matches: the reach |p − center| / radius of the entry (the
/// nearer end of a mix) and the cosine between the impulses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chosen {
    pub choice: Choice,
    pub reach: f32,
    pub cosine: f32,
}

fn vec3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

/// |p − center| / radius, with a radius of zero reaching only its center.
fn reach_of(landing: &Landing, point: Vec3) -> f32 {
    let d = (point - vec3(landing.center)).length();
    if landing.radius_m > 0.0 {
        d / landing.radius_m
    } else if d == 0.0 {
        0.0
    } else {
        f32::INFINITY
    }
}

/// Whether entry `e` is a declared excitation: the head of its strength family and no
/// mix level.
fn declared(portrait: &Portrait<'_>, e: u32) -> bool {
    portrait.strength_of(e).is_some_and(|(family, _)| family == e) && portrait.mix_of(e).is_none()
}

/// What plays an impulse `impulse` (N·s) at `point` (m), both in the portrait's frame.
/// `NOT_FINITE` for a non-finite argument, `OUT_OF_RANGE` for a zero impulse,
/// `MISSING_SECTION` without `HITS`, `NOT_FOUND` when no excitation reaches the point
/// along that direction.
pub fn choose(portrait: &Portrait<'_>, point: [f32; 3], impulse: [f32; 3]) -> QvResult<Chosen> {
    if !cfg!(feature = "hits") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    if point.iter().chain(&impulse).any(|x| !x.is_finite()) {
        return Err(Status::QV_ERROR_NOT_FINITE);
    }
    let (p, j) = (vec3(point), vec3(impulse));
    let size = j.length();
    if !(size > 0.0) || !size.is_finite() {
        return Err(Status::QV_ERROR_OUT_OF_RANGE);
    }
    if !portrait.has_landings() {
        return Err(Status::QV_ERROR_MISSING_SECTION);
    }
    let unit = j / size;
    let entries = portrait.meta().excitation_count;
    // The best single excitation: (entry, reach, cosine).
    let mut best: Option<(u32, f32, f32)> = None;
    for e in (0..entries).filter(|&e| declared(portrait, e)) {
        let Some(landing) = portrait.landing(e).filter(|l| l.momentum_n_s > 0.0) else { continue };
        let (reach, cosine) = (reach_of(&landing, p), unit.dot(vec3(landing.direction)));
        if reach > REACH || cosine < MIN_COSINE {
            continue;
        }
        let better = match best {
            None => true,
            Some((_, r, c)) => cosine > c || (cosine == c && reach < r),
        };
        if better {
            best = Some((e, reach, cosine));
        }
    }
    // The best mix of a pair with baked levels, when both ends reach the point.
    let mut mix: Option<(u32, u32, f32, f32, f32)> = None;
    for level in 0..entries {
        let Some((a, b, _)) = portrait.mix_of(level) else { continue };
        if (0..level).any(|earlier| portrait.mix_of(earlier).is_some_and(|(c, d, _)| (c, d) == (a, b) || (c, d) == (b, a))) {
            continue; // the pair was weighed at its first level
        }
        let (Some(la), Some(lb)) = (portrait.landing(a), portrait.landing(b)) else { continue };
        let reach = reach_of(&la, p).min(reach_of(&lb, p));
        if reach_of(&la, p) > REACH || reach_of(&lb, p) > REACH {
            continue;
        }
        let (pa, pb) = (vec3(la.direction) * la.momentum_n_s, vec3(lb.direction) * lb.momentum_n_s);
        // The impulse's projection on the pair's plane, x P_a + y P_b by least squares.
        let (gaa, gab, gbb) = (pa.dot(pa), pa.dot(pb), pb.dot(pb));
        let det = gaa * gbb - gab * gab;
        if !(det > 1e-12 * gaa * gbb) {
            continue; // parallel ends: a strength, not a mix
        }
        let (ja, jb) = (unit.dot(pa), unit.dot(pb));
        let (x, y) = ((gbb * ja - gab * jb) / det, (gaa * jb - gab * ja) / det);
        if !(x > 0.0 && y > 0.0) {
            continue;
        }
        let weight = y / (x + y);
        let cosine = unit.dot((pa * (1.0 - weight) + pb * weight).normalize_or_zero());
        if cosine >= MIN_COSINE && mix.is_none_or(|m| cosine > m.3) {
            mix = Some((a, b, weight, cosine, reach));
        }
    }
    match (best, mix) {
        (_, Some((a, b, weight, cosine, reach))) if best.is_none_or(|(_, _, c)| cosine > c) => {
            Ok(Chosen { choice: Choice::Mix { a, b, weight }, reach, cosine })
        }
        (Some((e, reach, cosine)), _) => {
            let landing = portrait.landing(e).ok_or(Status::QV_ERROR_MALFORMED)?;
            let strength = j.dot(vec3(landing.direction)) / landing.momentum_n_s;
            let (_, baked) = portrait.strength_of(e).ok_or(Status::QV_ERROR_MALFORMED)?;
            let choice = if (strength - baked).abs() <= SAME_STRENGTH * baked {
                Choice::Excite { excitation: e, strength: baked }
            } else {
                Choice::Scaled { excitation: e, strength }
            };
            Ok(Chosen { choice, reach, cosine })
        }
        (None, _) => Err(Status::QV_ERROR_NOT_FOUND),
    }
}
