//! The one playback loop: a script through a fresh player, frame by frame (the frame's
//! hits, one advance), for scoring, previews, studies and the demo.

use std::time::Instant;

use quaver::{Blend, Player, Portrait};

use super::script::Script;
use crate::error::{Error, Result};

/// Plays `script` through a new player of `portrait` at `frame_dt_s` per frame, calling
/// `each(frame, player)` after each frame's hits and advance. Returns the seconds spent
/// in the player's excite and advance calls (not in `each`).
pub fn play(portrait: Portrait<'_>, script: &Script, frame_dt_s: f32, each: impl FnMut(usize, &Player<'_, '_>) -> Result<()>) -> Result<f64> {
    play_timing_hits(portrait, script, frame_dt_s, Some(Blend::Matched), &mut Vec::new(), each)
}

/// `play`, playing hits with a strength by `blend` (`None`: ignore the strength, as an
/// engine without `excite_scaled` would, and play strength 1) and mixes with
/// `excite_mix_at` under `Blend::Matched` or `Blend::Linear` (the nearest baked weight
/// alone under any other blend, the first excitation alone under `None`), a hit with
/// neither by `excite` (by `excite_own` under `Blend::Nearest`), and pushing the seconds
/// of every excite call (its lookup) onto `hits`.
pub fn play_timing_hits(
    portrait: Portrait<'_>,
    script: &Script,
    frame_dt_s: f32,
    blend: Option<Blend>,
    hits: &mut Vec<(u32, f64)>,
    mut each: impl FnMut(usize, &Player<'_, '_>) -> Result<()>,
) -> Result<f64> {
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).map_err(|s| Error::player("player", s))?;
    let mut seconds = 0.0;
    for f in 0..script.frames {
        let t = Instant::now();
        for hit in script.struck_at(f) {
            let e = hit.excitation;
            let started = Instant::now();
            match (hit.mix, hit.strength, blend) {
                (Some((other, w)), _, Some(blend @ (Blend::Matched | Blend::Linear))) => player.excite_mix_at(e, other, w, blend),
                // Any other blend snaps a mix to its nearest baked weight.
                (Some((other, w)), _, Some(_)) => {
                    let b = portrait.mix_bracket(e, other, w.clamp(0.0, 1.0));
                    player.excite(if b.weight > 0.5 { b.above } else { b.below })
                }
                (None, Some(s), Some(blend)) => player.excite_at(e, s, blend),
                (None, None, Some(Blend::Nearest)) => player.excite_own(e),
                _ => player.excite(e),
            }
            .map_err(|s| Error::player(format!("frame {f}: excite {e}"), s))?;
            hits.push((e, started.elapsed().as_secs_f64()));
        }
        player.advance(frame_dt_s).map_err(|s| Error::player(format!("frame {f}: advance"), s))?;
        seconds += t.elapsed().as_secs_f64();
        each(f, &player)?;
    }
    Ok(seconds)
}

/// One played-back frame: positions (xyz per render vertex) and the reduced state.
pub struct Played {
    pub xyz: Vec<f32>,
    pub q: Vec<f32>,
}

/// Every frame of `script` played back, positions and reduced state.
pub fn played_frames(portrait_bytes: &[u8], script: &Script, frame_dt_s: f32) -> Result<Vec<Played>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let n = portrait.meta().vertex_count;
    let mut played = Vec::with_capacity(script.frames);
    play(portrait, script, frame_dt_s, |_, player| {
        let mut xyz = vec![0.0f32; 3 * n as usize];
        player.positions(0, n, &mut xyz).map_err(|s| Error::player("positions", s))?;
        played.push(Played { xyz, q: player.reduced_state().to_vec() });
        Ok(())
    })?;
    Ok(played)
}
