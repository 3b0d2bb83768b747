//! The scene file (TOML; docs/SCENE.md): what to simulate, how to excite it, how to
//! sample, reduce and pack. Unknown keys and bad values are errors that name the key and
//! its line.

mod build;
mod expand;
mod schema;

pub use build::Setup;
use schema::parse_up;
pub use schema::*;

use std::path::Path;

use crate::error::Error;
use crate::pack::Choice;

impl Scene {
    /// Force index (1-based into `forces`, 0 = none) that excitation `e` switches to.
    pub fn force_index(&self, e: usize) -> usize {
        let name = &self.excitations[e].force;
        if name.is_empty() {
            0
        } else {
            1 + self.forces.iter().position(|f| &f.name == name).unwrap_or(0)
        }
    }

    /// Parses TOML; errors carry the key and line (from the toml crate's spans).
    pub fn parse(text: &str, path: &Path) -> Result<Self, Error> {
        let invalid = |message: String| Error::Scene { path: path.to_path_buf(), message };
        let mut scene: Scene = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
        scene.check().map_err(invalid)?;
        scene.expand_strengths().map_err(invalid)?;
        scene.expand_mixes().map_err(invalid)?;
        Ok(scene)
    }

    /// Reads and parses the scene file at `path`.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    fn check(&self) -> Result<(), String> {
        if self.excitations.is_empty() {
            return Err("`excitations` must list at least one excitation".into());
        }
        for (i, e) in self.excitations.iter().enumerate() {
            if !(e.duration_s > 0.0) {
                return Err(format!("excitations[{i}] ({}): duration_s must be positive", e.name));
            }
            if !e.force.is_empty() && !self.forces.iter().any(|f| f.name == e.force) {
                return Err(format!("excitations[{i}] ({}): force '{}' is not defined in [[forces]]", e.name, e.force));
            }
            if self.excitations[..i].iter().any(|o| o.name == e.name) {
                return Err(format!("excitations[{i}]: name '{}' is used twice", e.name));
            }
        }
        let t = &self.transfer;
        if t.rays == 0 || t.rays > 1 << 16 {
            return Err(format!("transfer.rays = {}: must be 1 to 65536", t.rays));
        }
        if t.states == 0 {
            return Err("transfer.states must be at least 1".into());
        }
        if !(t.energy_tolerance >= 0.0 && t.energy_tolerance < 1.0) {
            return Err(format!("transfer.energy_tolerance = {}: must be in [0, 1)", t.energy_tolerance));
        }
        if !(1..=crate::transfer::MAX_RANK).contains(&t.max_rank) {
            return Err(format!("transfer.max_rank = {}: must be 1 to {}", t.max_rank, crate::transfer::MAX_RANK));
        }
        let s = &self.sampling;
        if s.walks == 0 || s.hits_per_walk == 0 || s.sample_every == 0 {
            return Err("sampling: walks, hits_per_walk and sample_every must be at least 1".into());
        }
        if !(0.0..=1.0).contains(&s.min_gap_fraction) {
            return Err(format!("sampling.min_gap_fraction must be in [0, 1], got {}", s.min_gap_fraction));
        }
        for (key, value) in [("burst_share", s.burst_share), ("burst_gap_fraction", s.burst_gap_fraction)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(format!("sampling.{key} must be in [0, 1], got {value}"));
            }
        }
        if !(self.reduction.energy_tolerance > 0.0 && self.reduction.energy_tolerance < 1.0) || self.reduction.max_r == 0 {
            return Err("reduction: energy_tolerance must be in (0, 1) and max_r at least 1".into());
        }
        if !(self.simulation.dt_s > 0.0) {
            return Err(format!("simulation.dt_s must be positive, got {}", self.simulation.dt_s));
        }
        if let Some(up) = &self.simulation.up {
            if parse_up(up).is_none() {
                return Err(format!("simulation.up = \"{up}\": expected one of \"+x\", \"-x\", \"+y\", \"-y\", \"+z\", \"-z\""));
            }
        }
        if let Some(g) = self.simulation.gravity_m_s2 {
            if g.iter().any(|x| !x.is_finite()) {
                return Err(format!("simulation.gravity_m_s2 = {g:?}: must be finite"));
            }
        }
        let regions = self.fixed.iter().enumerate().map(|(i, r)| (format!("fixed[{i}]"), r));
        let regions = regions.chain(self.forces.iter().map(|f| (format!("forces '{}'.region", f.name), &f.region)));
        for (name, region) in regions.chain(self.excitations.iter().map(|e| (format!("excitation '{}'.region", e.name), &e.region))) {
            region.check().map_err(|m| format!("{name}: {m}"))?;
        }
        self.check_rest_states()?;
        self.output.check()
    }

    /// A body pulled by a steady load with nothing to hold it (no fixed region, no
    /// obstacle to lie on) has no rest state: the static solve could only fail, after
    /// its Newton iterations. Refused up front, naming the load.
    fn check_rest_states(&self) -> Result<(), String> {
        if !self.fixed.is_empty() || !self.obstacles.is_empty() {
            return Ok(());
        }
        let g = self.gravity_m_s2();
        let pulls = |a: [f64; 3]| a.iter().zip(g).any(|(x, y)| x + y != 0.0);
        let unheld = |load: String| {
            Err(format!("{load} pulls the body and nothing holds it (no [[fixed]] region, no [[obstacles]]), so it has no rest state to play from: clamp a region, add a floor, or set the load to zero"))
        };
        if pulls([0.0; 3]) {
            return unheld(format!("gravity {g:?} m/s²"));
        }
        for e in &self.excitations {
            if let Some(f) = self.forces.iter().find(|f| f.name == e.force && pulls(f.acceleration_m_s2)) {
                return unheld(format!("force '{}' (switched on by excitation '{}')", f.name, e.name));
            }
        }
        Ok(())
    }

    /// The preview preset (`quaver bake --preview`): the first `PREVIEW_WALKS` walks of
    /// this bake (with the hits from rest), the rules of thumb instead of tuning, and a
    /// lighter transfer. The runs are the full bake's own (the same checkpoints), so
    /// baking in full afterwards simulates only the walks the preview left out. Returns
    /// what it changed, a line each.
    pub fn preview(&mut self) -> Vec<String> {
        let mut changed = Vec::new();
        let s = &mut self.sampling;
        if s.walks > PREVIEW_WALKS {
            changed.push(format!("walks {} -> {PREVIEW_WALKS} (the full bake's first {PREVIEW_WALKS}; it resumes them)", s.walks));
            s.walks = PREVIEW_WALKS;
        }
        if s.tuning_scripts > 0 {
            changed.push(format!("tuning_scripts {} -> 0 (the rules of thumb for tau_c and lambda)", s.tuning_scripts));
            s.tuning_scripts = 0;
        }
        let t = &mut self.transfer;
        let (states, rays) = (t.states.min(PREVIEW_TRANSFER_STATES), t.rays.min(PREVIEW_TRANSFER_RAYS));
        if self.output.pack_options(self.output.encoding()).choice(quaver::sections::transfer::TAG) != Choice::Off && (states, rays) != (t.states, t.rays) {
            changed.push(format!("transfer: {} -> {states} states, {} -> {rays} rays", t.states, t.rays));
        }
        (t.states, t.rays, t.played_scripts) = (states, rays, t.played_scripts.min(1));
        changed
    }
}

/// Walks a preview bake keeps.
pub const PREVIEW_WALKS: usize = 2;
/// Transfer states and rays a preview bake casts.
const PREVIEW_TRANSFER_STATES: usize = 64;
const PREVIEW_TRANSFER_RAYS: usize = 64;
