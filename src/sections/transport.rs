//! `LTRN`: the reduced linear dynamics about each force's rest state (optional, since
//! v1.5), which carry a mismatch δ between the body and the IRF it plays (or its rest
//! state) forward in time instead of only fading it.
//!
//! ```text
//! f32 [K][r][4 + r]   per force k, per mode i: the 2 × 2 generator S = (s00 s01 s10 s11)
//!                     of (zᵢ, żᵢ), then column i of the orthonormal r × r matrix V
//! ```
//!
//! A mismatch (δq, δq̇) is held in modal coordinates z = Vᵀδq, ż = Vᵀδq̇; each mode then
//! evolves by its own 2 × 2 exponential, (zᵢ, żᵢ)(τ) = exp(Sᵢ τ) (zᵢ, żᵢ)(0), and
//! δq(τ) = V z(τ). For a linear scene this is exact superposition: an IRF from the
//! nearest start plus the free motion of the difference is the motion from the true
//! start. The baker derives Sᵢ from the simulator's own integrator (its one-step map is
//! exp(Sᵢ h)), so at the sample times the transport reproduces what the simulator would
//! have done with the difference.
//!
//! Validation: every float finite and plausible, and each Sᵢ stable (trace ≤ 0 and
//! det ≥ 0: no eigenvalue with a positive real part), so a transported mismatch never
//! grows exponentially whatever the bytes.

use crate::bytes::{exact, f32s, product};
use crate::sections::meta::Meta;
use crate::sections::{all_plausible, fourcc, slot, Portrait, SectionInfo, Unbuilt, MALFORMED};
use crate::status::QvResult;

pub const TAG: u32 = fourcc(b"LTRN");

/// Without it (or in a build without `transport`) the player fades mismatches at rate λ
/// alone, as before v1.5: playback stays valid, only less accurate after hits that land
/// away from every stored start.
pub const INFO: SectionInfo = SectionInfo { tag: TAG, required: false, minor: 5, built: cfg!(feature = "transport"), unbuilt: Unbuilt::Skip, validate };

const SLOT: usize = slot(TAG);

fn layout<'a>(bytes: &'a [u8], m: &Meta) -> QvResult<&'a [f32]> {
    let r = m.reduced_dim as u64;
    f32s(exact(Some(bytes), product(&[m.force_count as u64, r, 4 + r, 4])?)?)
}

fn validate(p: &Portrait<'_>) -> QvResult<()> {
    let floats = layout(p.slot(SLOT).ok_or(MALFORMED)?, p.meta())?;
    all_plausible(floats)?;
    let row = 4 + p.reduced_dim();
    for mode in floats.chunks_exact(row) {
        let [a, b, c, d] = [mode[0], mode[1], mode[2], mode[3]];
        // In f64: the products of plausible floats overflow f32.
        let (trace, det) = (a as f64 + d as f64, a as f64 * d as f64 - b as f64 * c as f64);
        if trace > 0.0 || det < 0.0 {
            return Err(MALFORMED);
        }
    }
    Ok(())
}

/// The linear dynamics of one force: per mode its generator and its column of V.
#[derive(Clone, Copy)]
pub struct Transport<'a> {
    rows: &'a [f32],
    r: usize,
}

impl<'a> Transport<'a> {
    /// Mode i: (S as s00 s01 s10 s11, column i of V).
    pub fn mode(&self, i: usize) -> Option<([f32; 4], &'a [f32])> {
        let row = self.rows.get(i * (4 + self.r)..(i + 1) * (4 + self.r))?;
        let (s, column) = row.split_at(4);
        Some(([s[0], s[1], s[2], s[3]], column))
    }

    pub fn modes(&self) -> usize {
        self.r
    }
}

impl<'a> Portrait<'a> {
    /// The linear dynamics about force k's rest state, when stored and built with
    /// `transport`.
    pub fn transport(&self, force: u32) -> Option<Transport<'a>> {
        if !INFO.built {
            return None;
        }
        let floats = layout(self.slot(SLOT)?, &self.meta).ok()?;
        let r = self.reduced_dim();
        let per_force = r * (4 + r);
        let start = (force as usize).checked_mul(per_force)?;
        Some(Transport { rows: floats.get(start..start.checked_add(per_force)?)?, r })
    }
}

/// The larger real part of S's eigenvalues (≤ 0 for a validated S, up to rounding): how
/// fast the slowest part of a mode decays, so exp(S τ) is at most of order
/// e^(rate τ).
pub fn slowest_rate(s: [f32; 4]) -> f32 {
    let (m, disc) = centre_and_discriminant(s);
    if disc < 0.0 {
        m
    } else {
        m + libm::sqrtf(disc)
    }
}

/// m = tr S / 2 and m² − det S: S's eigenvalues are m ± √(m² − det S).
#[inline(always)]
fn centre_and_discriminant([a, b, c, d]: [f32; 4]) -> (f32, f32) {
    let m = 0.5 * (a + d);
    (m, m * m - (a * d - b * c))
}

/// exp(S τ) for a stable 2 × 2 generator S = (a b; c d), τ ≥ 0, in closed form:
/// e^(mτ) (C I + D (S − m I)) with m = tr/2 and, by the sign of m² − det, C, D the
/// cos/sin, cosh/sinh or 1/τ of κτ (κ² = |m² − det|). The hyperbolic case is summed as
/// exponentials of the two (non-positive) eigenvalues, so nothing overflows.
pub fn exp2(s: [f32; 4], tau: f32) -> [f32; 4] {
    let [a, b, c, d] = s;
    let (m, disc) = centre_and_discriminant(s);
    let (cc, dd) = if disc < 0.0 {
        let kappa = libm::sqrtf(-disc);
        let e = libm::expf(m * tau);
        let (sin, cos) = libm::sincosf(kappa * tau);
        (e * cos, e * sin / kappa)
    } else {
        let kappa = libm::sqrtf(disc);
        let (hi, lo) = (libm::expf((m + kappa) * tau), libm::expf((m - kappa) * tau));
        if kappa * tau > 1e-4 {
            (0.5 * (hi + lo), 0.5 * (hi - lo) / kappa)
        } else {
            // sinh(κτ)/κ → τ: the critically damped limit.
            let e = libm::expf(m * tau);
            (e, e * tau)
        }
    };
    [cc + dd * (a - m), dd * b, dd * c, cc + dd * (d - m)]
}
