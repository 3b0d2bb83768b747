//! Held-out interaction scripts: which excitation fires at which frame, by regime
//! (single hits from rest, sparse hits, dense hits), seeded apart from the bake's walks.

use crate::rng::SplitMix;
use crate::scene::Scene;

/// How hits are spaced in a script.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regime {
    /// One hit from rest.
    Single,
    /// Hits with gaps ≥ T.
    Sparse,
    /// Hits with gaps ≪ T, rapid repeats included.
    Dense,
}

impl Regime {
    pub const ALL: [Regime; 3] = [Regime::Single, Regime::Sparse, Regime::Dense];

    pub fn name(self) -> &'static str {
        match self {
            Regime::Single => "single hit from rest",
            Regime::Sparse => "sparse hits (gaps >= T)",
            Regime::Dense => "dense hits (gaps << T)",
        }
    }
}

/// A script: (frame, excitation) hits over `frames` frames, hits in frame order.
#[derive(Clone, Debug)]
pub struct Script {
    pub regime: Regime,
    pub hits: Vec<(usize, u32)>,
    /// Per hit, the multiple of its excitation's designer Δv it strikes with
    /// (`excite_scaled`); empty = palette hits (`excite`, each entry's own strength).
    pub strengths: Vec<f32>,
    /// Per hit, the excitation mixed into it and that one's weight w: the hit strikes
    /// with (1 − w) Δv + w Δv_mixed (`excite_mix`); empty = no mixes.
    pub mixes: Vec<(u32, f32)>,
    pub frames: usize,
}

/// One hit of a script: its excitation, strength and mix (see `Script`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub excitation: u32,
    pub strength: Option<f32>,
    pub mix: Option<(u32, f32)>,
}

impl Script {
    /// The excitations that fire at `frame`, in order (several may share a frame).
    pub fn hits_at(&self, frame: usize) -> impl Iterator<Item = u32> + '_ {
        self.struck_at(frame).map(|hit| hit.excitation)
    }

    /// `hits_at` with each hit's strength and mix.
    pub fn struck_at(&self, frame: usize) -> impl Iterator<Item = Hit> + '_ {
        self.hits.iter().enumerate().filter(move |(_, &(at, _))| at == frame).map(|(i, &(_, excitation))| Hit {
            excitation,
            strength: self.strengths.get(i).copied(),
            mix: self.mixes.get(i).copied(),
        })
    }

    /// Every `period` frames the next excitation of the palette, over `frames` frames.
    pub fn periodic(excitations: u32, period: usize, frames: usize) -> Self {
        let hits = (0..frames).step_by(period.max(1)).enumerate().map(|(i, f)| (f, i as u32 % excitations.max(1))).collect();
        Script { regime: Regime::Sparse, hits, strengths: Vec::new(), mixes: Vec::new(), frames }
    }
}

/// Where the strengths of `strength_scripts` are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrengthDraw {
    /// Log-uniform over the excitation's baked range.
    Inside,
    /// 1.1–1.5× beyond either end of it (the player clamps).
    Outside,
}

/// `per_regime` scripts of each regime whose hits are the scene's excitations with a
/// strength range, at strengths drawn by `draw`; empty when no excitation has a range.
pub fn strength_scripts(scene: &Scene, frame_dt_s: f64, per_regime: usize, seed: u64, draw: StrengthDraw) -> Vec<Script> {
    let families = scene.ranged();
    if families.is_empty() {
        return Vec::new();
    }
    let salt = match draw {
        StrengthDraw::Inside => 0x5157_0000_0000_0001,
        StrengthDraw::Outside => 0x5157_0000_0000_0002,
    };
    let mut rng = SplitMix(seed ^ salt);
    let mut out = Vec::new();
    for mut script in scripts(scene, frame_dt_s, per_regime, seed ^ salt) {
        script.strengths.clear();
        for (n, hit) in script.hits.iter_mut().enumerate() {
            let (e, [lo, hi]) = families[(rng.next_u64() % families.len() as u64) as usize];
            hit.1 = e as u32;
            let s = match draw {
                StrengthDraw::Inside => lo * (hi / lo).powf(rng.unit()),
                StrengthDraw::Outside if n % 2 == 0 => lo / rng.range(1.1, 1.5),
                StrengthDraw::Outside => hi * rng.range(1.1, 1.5),
            };
            script.strengths.push(s as f32);
        }
        out.push(script);
    }
    out
}

/// Pairs (a, b), a < b, of declared excitations under the same force: what `excite_mix`
/// can blend.
pub fn mixable_pairs(scene: &Scene) -> Vec<(u32, u32)> {
    let declared = scene.declared();
    let mut pairs = Vec::new();
    for (i, &a) in declared.iter().enumerate() {
        for &b in &declared[i + 1..] {
            if scene.force_index(a) == scene.force_index(b) {
                pairs.push((a as u32, b as u32));
            }
        }
    }
    pairs
}

/// `per_regime` scripts of each regime whose every hit mixes a random pair of
/// `mixable_pairs` (in random order) with a weight drawn uniformly in [0, 1]; empty when
/// the scene has no such pair.
pub fn mix_scripts(scene: &Scene, frame_dt_s: f64, per_regime: usize, seed: u64) -> Vec<Script> {
    let pairs = mixable_pairs(scene);
    if pairs.is_empty() {
        return Vec::new();
    }
    let salt = 0x4D49_0000_0000_0001;
    let mut rng = SplitMix(seed ^ salt);
    let mut out = Vec::new();
    for mut script in scripts(scene, frame_dt_s, per_regime, seed ^ salt) {
        for hit in script.hits.iter_mut() {
            let (a, b) = pairs[(rng.next_u64() % pairs.len() as u64) as usize];
            let (a, b) = if rng.next_u64() % 2 == 0 { (a, b) } else { (b, a) };
            hit.1 = a;
            script.mixes.push((b, rng.unit() as f32));
        }
        out.push(script);
    }
    out
}

/// `per_regime` held-out scripts of each regime at frame step `frame_dt_s`, striking the
/// scene's declared excitations.
pub fn scripts(scene: &Scene, frame_dt_s: f64, per_regime: usize, seed: u64) -> Vec<Script> {
    let mut rng = SplitMix(seed ^ 0xE7A1_0000_0000_0001);
    // Palette hits strike the declared excitations (at strength 1); `strength_scripts`
    // strikes between and beyond their baked strengths.
    let declared = scene.declared();
    let e_count = declared.len() as u64;
    let t_max = scene.excitations.iter().map(|e| e.duration_s).fold(0.0, f64::max);
    let frames_of = |t: f64| (t / frame_dt_s).round() as usize;
    let mut out = Vec::new();
    for regime in Regime::ALL {
        for n in 0..per_regime {
            let (count, gap_lo, gap_hi) = match regime {
                Regime::Single => (1, 0.0, 0.0),
                Regime::Sparse => (3, 1.0, 2.0),
                Regime::Dense => (6, 0.02, 0.25),
            };
            let mut hits = Vec::new();
            let mut frame = 1;
            for _ in 0..count {
                // Single hits take the excitations in turn, so E scripts cover each one
                // from rest (the draw still advances the generator).
                let drawn = rng.next_u64() % e_count;
                let e = declared[if regime == Regime::Single { n as u64 % e_count } else { drawn } as usize] as u32;
                hits.push((frame, e));
                frame += frames_of(t_max * rng.range(gap_lo, gap_hi)).max(if regime == Regime::Dense { 0 } else { 1 });
            }
            out.push(Script { regime, hits, strengths: Vec::new(), mixes: Vec::new(), frames: frame + frames_of(2.0 * t_max) });
        }
    }
    out
}
