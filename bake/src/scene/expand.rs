//! What a scene's palette becomes: strength ranges expanded into levels, mixes into
//! palette entries between two excitations, and the draws of walks over them.

use super::schema::{format_strength, ExcitationSpec, MixLevel, DEFAULT_MIX_LEVELS, DEFAULT_STRENGTH_LEVELS};
use super::Scene;

impl Scene {
    /// The strengths each declared excitation is baked with: strength 1 clamped into
    /// its range, then the rest of its levels.
    pub fn strength_levels(e: &ExcitationSpec) -> Result<Vec<f64>, String> {
        let Some([lo, hi]) = e.strength else {
            return match e.strength_levels {
                None | Some(1) => Ok(vec![1.0]),
                Some(_) => Err(format!("excitation '{}': strength_levels needs a strength = [lowest, highest] range", e.name)),
            };
        };
        if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
            return Err(format!("excitation '{}': strength = [{lo}, {hi}] must be a range 0 < lowest <= highest", e.name));
        }
        let n = e.strength_levels.unwrap_or(if lo == hi { 1 } else { DEFAULT_STRENGTH_LEVELS });
        if n == 0 || (n == 1 && lo != hi) || n > 64 {
            return Err(format!("excitation '{}': strength_levels = {n} must be 2 to 64 for a range (1 when lowest = highest)", e.name));
        }
        let base = 1.0f64.clamp(lo, hi);
        if n == 1 {
            return Ok(vec![base]);
        }
        // Geometric on each side of the base, with the n − 1 steps shared between the two
        // sides in proportion to their log-lengths (at least one step on a side that has
        // length), so the base is always a level and the ratios stay close to even.
        let (below, above) = ((base / lo).ln(), (hi / base).ln());
        let mut down = ((n - 1) as f64 * below / (below + above)).round() as usize;
        if below > 0.0 && above > 0.0 {
            down = down.clamp(1, n - 2);
        }
        let up = n - 1 - down;
        let mut levels = vec![base];
        levels.extend((1..=down).map(|i| base * (lo / base).powf(i as f64 / down as f64)));
        levels.extend((1..=up).map(|i| base * (hi / base).powf(i as f64 / up as f64)));
        Ok(levels)
    }

    /// Appends a palette entry per extra strength level after the declared excitations
    /// (whose indices stay what the scene says), each with its Δv scaled.
    pub(super) fn expand_strengths(&mut self) -> Result<(), String> {
        let declared = self.excitations.len();
        for i in 0..declared {
            let levels = Self::strength_levels(&self.excitations[i])?;
            let base = &mut self.excitations[i];
            base.family = i;
            base.scale = levels[0];
            let spec = base.clone();
            for &s in &levels[1..] {
                let name = format!("{}@{}", spec.name, format_strength(s));
                if self.excitations.iter().any(|o| o.name == name) {
                    return Err(format!("excitation '{}': the name '{name}' of its strength level {s} is already used", spec.name));
                }
                self.excitations.push(ExcitationSpec { name, scale: s, ..spec.clone() });
            }
        }
        if self.excitations.len() > declared && self.excitations.len() > quaver::sections::strengths::MAX_ENTRIES as usize {
            return Err(format!(
                "{} palette entries with their strength levels; a portrait holds at most {}",
                self.excitations.len(),
                quaver::sections::strengths::MAX_ENTRIES
            ));
        }
        Ok(())
    }

    /// Appends, after the strength levels, a palette entry per mix level of each
    /// declared excitation with a `mix_with`.
    pub(super) fn expand_mixes(&mut self) -> Result<(), String> {
        for a in self.declared() {
            let spec = self.excitations[a].clone();
            let Some(with) = &spec.mix_with else {
                if spec.mix_levels.is_some() {
                    return Err(format!("excitation '{}': mix_levels needs a mix_with = \"<excitation>\"", spec.name));
                }
                continue;
            };
            let b = self.declared().into_iter().find(|&b| &self.excitations[b].name == with);
            let Some(b) = b.filter(|&b| b != a) else {
                return Err(format!("excitation '{}': mix_with = \"{with}\" names no other declared excitation", spec.name));
            };
            if self.force_index(a) != self.force_index(b) {
                return Err(format!("excitation '{}': mix_with = \"{with}\" switches to another force; a mix needs one force", spec.name));
            }
            let n = spec.mix_levels.unwrap_or(DEFAULT_MIX_LEVELS);
            if !(1..=16).contains(&n) {
                return Err(format!("excitation '{}': mix_levels = {n} must be 1 to 16", spec.name));
            }
            let other = self.excitations[b].clone();
            let (other_region, duration_s) = ((other.region.clone(), other.delta_velocity_m_s), spec.duration_s.max(other.duration_s));
            for k in 1..=n {
                let weight = k as f64 / (n + 1) as f64;
                let name = format!("{}+{}@{}", spec.name, other.name, format_strength(weight));
                if self.excitations.iter().any(|o| o.name == name) {
                    return Err(format!("excitation '{}': the name '{name}' of its mix level {weight} is already used", spec.name));
                }
                let mix = Some(MixLevel { a, b, weight, other: Box::new(other_region.clone()) });
                let family = self.excitations.len();
                self.excitations.push(ExcitationSpec {
                    name,
                    duration_s,
                    strength: None,
                    strength_levels: None,
                    mix_with: None,
                    mix_levels: None,
                    mix,
                    family,
                    scale: 1.0,
                    ..spec.clone()
                });
            }
        }
        let levels = self.excitations.iter().any(|e| e.mix.is_some());
        if levels && self.excitations.len() > quaver::sections::mixes::MAX_ENTRIES as usize {
            return Err(format!(
                "{} palette entries with their mix levels; a portrait holds at most {}",
                self.excitations.len(),
                quaver::sections::mixes::MAX_ENTRIES
            ));
        }
        Ok(())
    }

    /// The declared excitations (each heads its strength family), in palette order.
    pub fn declared(&self) -> Vec<usize> {
        (0..self.excitations.len()).filter(|&i| self.excitations[i].family == i && self.excitations[i].mix.is_none()).collect()
    }

    /// A palette entry for a random hit: declared excitation `draw` modulo their count,
    /// then, for one baked at several strengths or heading mix levels, one of those
    /// entries (itself included) `level_draw()` modulo their count (drawn only then, so
    /// a scene without ranges or mixes draws as it always has).
    pub fn draw_entry(&self, draw: u64, level_draw: impl FnOnce() -> u64) -> usize {
        let declared = self.declared();
        let head = declared[(draw % declared.len() as u64) as usize];
        // Its strength levels and the mix levels it heads.
        let levels: Vec<usize> = (0..self.excitations.len())
            .filter(|&i| self.excitations[i].family == head || self.excitations[i].mix.as_ref().is_some_and(|m| m.a == head))
            .collect();
        if levels.len() == 1 {
            head
        } else {
            levels[(level_draw() % levels.len() as u64) as usize]
        }
    }

    /// The declared excitations with a strength range wider than one strength, and
    /// their ranges, in palette order.
    pub fn ranged(&self) -> Vec<(usize, [f64; 2])> {
        self.declared().into_iter().filter_map(|i| self.excitations[i].strength.filter(|[lo, hi]| lo < hi).map(|range| (i, range))).collect()
    }

    /// True when some excitation is baked at more than one strength.
    pub fn has_strength_families(&self) -> bool {
        self.excitations.iter().enumerate().any(|(i, e)| e.family != i)
    }

    /// True when some palette entry is baked beside neighbours: other strengths of its
    /// family, or other weights of a mix (what `qv_player_excite` weighs besides its own).
    pub fn has_neighbours(&self) -> bool {
        self.has_strength_families() || self.excitations.iter().any(|e| e.mix.is_some())
    }
}
