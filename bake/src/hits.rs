//! A script of hits in time (TOML), played through the real player frame by frame: what
//! `quaver view --record` films and `quaver export --script` bakes into a glTF
//! animation.
//!
//! ```toml
//! fps = 30            # frames per second of playback
//! duration_s = 3.0
//! width = 960         # page size in pixels (`quaver view --record` only)
//! height = 600
//! [[hits]]
//! at_s = 0.2
//! excitation = "push" # a name, or an index as a string ("0")
//! strength = 1.5      # optional: qv_player_excite_scaled (absent: qv_player_excite)
//! mix_with = "flick"  # optional: qv_player_excite_mix(excitation, mix_with, weight)
//! weight = 0.5
//! ```

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HitScript {
    #[serde(default = "default_fps")]
    pub fps: f64,
    pub duration_s: f64,
    /// The page's size for a recording.
    #[serde(default)]
    pub width: Option<u32>,
    #[serde(default)]
    pub height: Option<u32>,
    #[serde(default)]
    pub hits: Vec<Hit>,
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Hit {
    pub at_s: f64,
    pub excitation: String,
    /// Absent: `qv_player_excite`; present: `qv_player_excite_scaled`.
    #[serde(default)]
    pub strength: Option<f32>,
    #[serde(default)]
    pub mix_with: Option<String>,
    #[serde(default)]
    pub weight: f32,
}

fn default_fps() -> f64 {
    30.0
}

/// A hit as the player takes it: the palette entry, and a strength or a mix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Call {
    Plain { excitation: u32 },
    Scaled { excitation: u32, strength: f32 },
    Mix { a: u32, b: u32, weight: f32 },
}

/// The reduced state q of every frame, frame k at k / fps seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Played {
    pub fps: f64,
    pub q: Vec<Vec<f32>>,
}

impl HitScript {
    /// Reads and checks a script file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = String::from_utf8_lossy(&crate::error::read(path)?).into_owned();
        let bad = |message: String| Error::Scene { path: path.to_path_buf(), message };
        let script: HitScript = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
        if !(script.fps > 0.0 && script.fps <= 240.0 && script.duration_s > 0.0 && script.duration_s <= 600.0) {
            return Err(bad("fps must be in (0, 240] and duration_s in (0, 600]".into()));
        }
        if let Some((i, h)) = script
            .hits
            .iter()
            .enumerate()
            .find(|(_, h)| !(h.at_s >= 0.0 && h.at_s.is_finite() && h.strength.is_none_or(f32::is_finite) && (0.0..=1.0).contains(&h.weight)))
        {
            return Err(bad(format!("hits[{i}] (at {} s): at_s must be ≥ 0, strength finite and weight in [0, 1]", h.at_s)));
        }
        Ok(script)
    }

    /// Frames written: `duration_s · fps`, rounded.
    pub fn frames(&self) -> usize {
        (self.duration_s * self.fps).round() as usize
    }

    /// Each hit's time and call, in time order, its names resolved in `names` (an
    /// index as a string works too). `path` names the script in errors.
    pub fn calls(&self, names: &[String], path: &Path) -> Result<Vec<(f64, Call)>> {
        let index_of = |name: &str| names.iter().position(|n| n == name).or_else(|| name.parse().ok().filter(|&i: &usize| i < names.len()));
        let bad = |h: &Hit, name: &str| Error::Scene {
            path: path.to_path_buf(),
            message: format!("hit at {} s: no excitation {name:?} (the portrait has {})", h.at_s, names.join(", ")),
        };
        let mut calls = Vec::new();
        for h in &self.hits {
            let e = index_of(&h.excitation).ok_or_else(|| bad(h, &h.excitation))? as u32;
            let call = match &h.mix_with {
                Some(other) => Call::Mix { a: e, b: index_of(other).ok_or_else(|| bad(h, other))? as u32, weight: h.weight },
                None => match h.strength {
                    Some(strength) => Call::Scaled { excitation: e, strength },
                    None => Call::Plain { excitation: e },
                },
            };
            calls.push((h.at_s, call));
        }
        calls.sort_by(|x, y| x.0.total_cmp(&y.0));
        Ok(calls)
    }
}

/// The excitation names of a portrait (indices as names when it stores none).
pub fn names(portrait: &quaver::Portrait<'_>) -> Vec<String> {
    (0..portrait.meta().excitation_count).map(|e| portrait.name(e).map_or_else(|| e.to_string(), str::to_string)).collect()
}

/// Plays `calls` from rest through the player, advancing to each hit's exact time, and
/// records q at every frame.
pub fn play(portrait: &quaver::Portrait<'_>, calls: &[(f64, Call)], fps: f64, frames: usize) -> Result<Played> {
    let mut buffer = vec![0.0f32; quaver::Player::buffer_len(portrait)];
    let mut player = quaver::Player::new(*portrait, &mut buffer).map_err(|s| Error::player("player", s))?;
    let mut now = 0.0f64;
    let mut next = 0;
    let mut q = Vec::with_capacity(frames);
    for frame in 0..frames {
        let t = frame as f64 / fps;
        while let Some(&(at, call)) = calls.get(next).filter(|c| c.0 <= t) {
            player.advance((at - now) as f32).map_err(|s| Error::player("advance", s))?;
            now = at;
            match call {
                Call::Plain { excitation } => player.excite(excitation),
                Call::Scaled { excitation, strength } => player.excite_scaled(excitation, strength),
                Call::Mix { a, b, weight } => player.excite_mix(a, b, weight),
            }
            .map_err(|s| Error::player(format!("hit at {at} s"), s))?;
            next += 1;
        }
        player.advance((t - now) as f32).map_err(|s| Error::player("advance", s))?;
        now = t;
        q.push(player.reduced_state().to_vec());
    }
    Ok(Played { fps, q })
}
