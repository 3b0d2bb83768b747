//! Player stress: millions of random advances and excitations must stay finite.

use std::time::Instant;

use quaver::{Player, Portrait};

use crate::error::{Error, Result};
use crate::rng::SplitMix;

/// What `stress` saw.
#[derive(Clone, Copy, Debug)]
pub struct StressReport {
    pub advances: u64,
    pub excitations: u64,
    /// Largest |q| component seen.
    pub max_abs_q: f32,
    pub all_finite: bool,
    pub seconds: f64,
}

/// `advances` advances with random dt in [0, 0.1] s and a random excitation before one
/// in ten of them.
pub fn stress(portrait_bytes: &[u8], advances: u64, seed: u64) -> Result<StressReport> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).map_err(|s| Error::player("player", s))?;
    let mut rng = SplitMix(seed);
    let e_count = portrait.meta().excitation_count as u64;
    let mut report = StressReport { advances, excitations: 0, max_abs_q: 0.0, all_finite: true, seconds: 0.0 };
    let start = Instant::now();
    for _ in 0..advances {
        let bits = rng.next_u64();
        if bits % 10 == 0 {
            player.excite(((bits >> 8) % e_count) as u32).map_err(|s| Error::player("stress: excite", s))?;
            report.excitations += 1;
        }
        player.advance(((bits >> 32) as f64 / u32::MAX as f64 * 0.1) as f32).map_err(|s| Error::player("stress: advance", s))?;
        for &q in player.reduced_state() {
            report.all_finite &= q.is_finite();
            report.max_abs_q = report.max_abs_q.max(q.abs());
        }
    }
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

impl StressReport {
    /// One line for the terminal.
    pub fn line(&self) -> String {
        format!(
            "player stress: {} advances (dt in [0, 0.1] s), {} excitations, {:.2} s: all finite {}, largest |q| {:.3e}",
            self.advances, self.excitations, self.seconds, self.all_finite, self.max_abs_q
        )
    }
}
