//! The scene file (TOML; docs/SCENE.md): what to simulate, how to excite it, how to
//! sample, reduce and pack. Unknown keys and bad values are errors that name the key and
//! its line.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::DVec3;
use quaver::sections::meta::UpAxis;
use serde::Deserialize;

use crate::error::Error;
use crate::pack::{Choice, PackOptions};
use crate::sim::fem::{ForceField, Region};
use crate::sim::material::{Material, Model};
use crate::sim::mesh::TetMesh;
use crate::sim::meshio::{self, Embedding};
use crate::sim::obstacle::Obstacle;
use crate::sim::{generate, FemSimulator, SimConfig, Simulator};

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub mesh: MeshSpec,
    pub material: MaterialSpec,
    #[serde(default)]
    pub simulation: SimulationSpec,
    #[serde(default)]
    pub fixed: Vec<RegionSpec>,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    #[serde(default)]
    pub forces: Vec<ForceSpec>,
    pub excitations: Vec<ExcitationSpec>,
    #[serde(default)]
    pub sampling: SamplingSpec,
    #[serde(default)]
    pub reduction: ReductionSpec,
    #[serde(default)]
    pub output: OutputSpec,
    /// How radiance transfer is computed, when `[output] transfer = true`.
    #[serde(default)]
    pub transfer: crate::transfer::TransferSpec,
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
pub enum MeshSpec {
    /// A box beam along +x from the origin.
    Beam { length_m: f64, width_m: f64, height_m: f64, cells_through: usize },
    /// A trunk up +z with side branches, on a lattice of cell edge `cell_m`.
    Plant { height_m: f64, branches: usize, cell_m: f64 },
    /// A surface mesh (OBJ or glTF) embedded in a lattice of cell edge `cell_m`.
    Surface {
        path: PathBuf,
        cell_m: f64,
        #[serde(default = "one")]
        scale: f64,
    },
    /// A tet mesh: Gmsh `.msh` or TetGen `.node` (with its `.ele`).
    Tets {
        path: PathBuf,
        #[serde(default = "one")]
        scale: f64,
    },
}

fn one() -> f64 {
    1.0
}

/// A strength as a short name suffix: up to three significant decimals.
fn format_strength(s: f64) -> String {
    let text = format!("{s:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum ModelSpec {
    StableNeoHookean,
    Corotational,
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    #[serde(default = "default_model")]
    pub model: ModelSpec,
    pub youngs_modulus_pa: f64,
    pub poisson_ratio: f64,
    pub density_kg_m3: f64,
    #[serde(default)]
    pub mass_damping_per_s: f64,
    #[serde(default)]
    pub stiffness_damping_s: f64,
}

fn default_model() -> ModelSpec {
    ModelSpec::StableNeoHookean
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    pub dt_s: f64,
    /// Absent: 9.81 m/s² against `up`.
    pub gravity_m_s2: Option<[f64; 3]>,
    /// Which way is up in the mesh's frame: `"+x"`, `"-x"`, `"+y"`, `"-y"`, `"+z"`,
    /// `"-z"`. Absent: the asset's convention (glTF and OBJ: +y), else +z.
    pub up: Option<String>,
    /// Barrier activation distance; 0 = 1e-3 of the bounding-box diagonal.
    pub contact_distance_m: f64,
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self { dt_s: 1.0 / 60.0, gravity_m_s2: None, up: None, contact_distance_m: 0.0 }
    }
}

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "kebab-case")]
pub enum RegionSpec {
    All,
    Box {
        min: [f64; 3],
        max: [f64; 3],
    },
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    /// The simulation vertices within `radius` of any of `points` (a painted vertex
    /// group, as the Blender add-on writes it).
    Points {
        points: Vec<[f64; 3]>,
        radius: f64,
    },
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "kebab-case")]
pub enum ObstacleSpec {
    Plane { point: [f64; 3], normal: [f64; 3] },
    Sphere { center: [f64; 3], radius: f64 },
    Box { min: [f64; 3], max: [f64; 3] },
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    pub name: String,
    pub region: RegionSpec,
    /// Acceleration added on the region while the force is on (N/kg).
    pub acceleration_m_s2: [f64; 3],
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    pub name: String,
    /// Vertices (of the rest shape) that receive the impulse.
    pub region: RegionSpec,
    /// Velocity change given to those vertices (m/s): the impulse is I = m Δv.
    pub delta_velocity_m_s: [f64; 3],
    /// Name of the force switched on with it; empty = none.
    #[serde(default)]
    pub force: String,
    /// Duration T_e of its IRFs.
    pub duration_s: f64,
    /// A range [lowest, highest] of multiples of `delta_velocity_m_s` the game may hit
    /// with (`qv_player_excite_scaled`); absent = the one strength 1.
    #[serde(default)]
    pub strength: Option<[f64; 2]>,
    /// How many strengths of the range to bake, from its lowest to its highest, spaced
    /// geometrically on either side of strength 1 (always one of them, clamped into the
    /// range).
    #[serde(default)]
    pub strength_levels: Option<usize>,
    /// Another declared excitation of the same force the game may hit in between with
    /// (`qv_player_excite_mix`): the hits (1 − w) Δv + w Δv_other are baked as extra
    /// palette entries at `mix_levels` weights w spread evenly over (0, 1).
    #[serde(default)]
    pub mix_with: Option<String>,
    /// How many weights to bake between this one and `mix_with` (default 3: 0.25, 0.5,
    /// 0.75).
    #[serde(default)]
    pub mix_levels: Option<usize>,
    /// Filled by `Scene::parse` for a mix level: what it mixes.
    #[serde(skip)]
    pub mix: Option<MixLevel>,
    /// Filled by `Scene::parse`: the palette entry that heads this one's strength family
    /// (itself for a declared excitation) and the strength it is baked with.
    #[serde(skip)]
    pub family: usize,
    #[serde(skip, default = "one")]
    pub scale: f64,
}

/// A palette entry between two declared excitations a (this entry's own region and Δv)
/// and b: it strikes with (1 − weight) Δv_a + weight Δv_b.
#[derive(Debug, Clone, PartialEq)]
pub struct MixLevel {
    pub a: usize,
    pub b: usize,
    pub weight: f64,
    /// b's region and Δv.
    pub other: Box<(RegionSpec, [f64; 3])>,
}

/// Weights baked when `mix_with` gives no `mix_levels`.
pub const DEFAULT_MIX_LEVELS: usize = 3;

/// Strengths baked when a range gives no `strength_levels`.
pub const DEFAULT_STRENGTH_LEVELS: usize = 4;

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SamplingSpec {
    /// Independent random walks (each starts from rest; walks run in parallel).
    pub walks: usize,
    /// Excitations per walk; each next one hits at a random gap into the previous IRF.
    pub hits_per_walk: usize,
    pub seed: u64,
    /// Gaps are drawn uniformly from [min_gap_fraction, 1] × T_e of the IRF being played.
    pub min_gap_fraction: f64,
    /// Share of the walks that fire their hits in bursts, as games do (a volley, a
    /// flurry of blows): gaps uniform in [0, burst_gap_fraction] × T_e, two hits in one
    /// step included.
    pub burst_share: f64,
    pub burst_gap_fraction: f64,
    /// Duration of continuation IRFs.
    pub continuation_s: f64,
    /// Longest continuation chain after one IRF.
    pub max_chain: usize,
    /// A chain stops when every vertex is within this fraction of the bounding-box
    /// diagonal of its rest position and slower than that per second.
    pub rest_fraction: f64,
    /// Record every n-th simulator step.
    pub sample_every: usize,
    /// Held-out scripts per regime (seeded apart from the walks and from `quaver eval`)
    /// on which the bake chooses the lookup's τ_c and λ and reports each regime's
    /// coverage; 0 keeps the rules of thumb and reports none.
    pub tuning_scripts: usize,
    /// Before the walks, record every excitation from every rest state it can find the
    /// body in (no force, and each force an excitation switches on).
    pub from_rest: bool,
}

impl SamplingSpec {
    /// Whether walk `w` fires in bursts: `burst_share` of the walks, spread evenly over
    /// the walk indices (so any prefix of the walks, and any shard, has its share).
    pub fn is_burst(&self, w: usize) -> bool {
        ((w + 1) as f64 * self.burst_share).floor() > (w as f64 * self.burst_share).floor()
    }
}

impl Default for SamplingSpec {
    fn default() -> Self {
        Self {
            walks: 8,
            hits_per_walk: 6,
            seed: 1,
            min_gap_fraction: 0.1,
            burst_share: 0.5,
            burst_gap_fraction: 0.25,
            continuation_s: 0.5,
            max_chain: 12,
            rest_fraction: 1e-3,
            sample_every: 1,
            tuning_scripts: 2,
            from_rest: true,
        }
    }
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ReductionSpec {
    /// Largest fraction of mass-weighted displacement energy the basis may miss.
    pub energy_tolerance: f64,
    pub max_r: usize,
    /// Power iterations of the randomised SVD (more = more accurate tail).
    pub power_iterations: usize,
}

impl Default for ReductionSpec {
    fn default() -> Self {
        Self { energy_tolerance: 1e-3, max_r: 24, power_iterations: 2 }
    }
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum EncodingSpec {
    F32,
    F16,
    Fixed16,
}

/// `[output]`: the trajectory encoding, and one key per optional portrait section
/// (`pack::OPTIONAL`: `velocities`, `names`, `normals`, `bounds`, `normal_basis`, ...),
/// each `true`, `false` or, where the section takes it, `"auto"`.
/// How the basis is stored (`[output] basis`).
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum BasisSpec {
    /// [vertex][mode][xyz] f32, for engines built against the v0.1 `qv_basis`.
    Vertex,
    /// Blocks of 8 vertices, f32: the fastest CPU reconstruction.
    Blocked,
    /// Blocks of 8 vertices, f16: half the bytes.
    BlockedF16,
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(default)]
pub struct OutputSpec {
    pub encoding: EncodingSpec,
    pub basis: BasisSpec,
    /// Section keys as written; checked against the writers by `Scene::check`.
    #[serde(flatten)]
    pub sections: BTreeMap<String, toml::Value>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { encoding: EncodingSpec::F32, basis: BasisSpec::Blocked, sections: BTreeMap::new() }
    }
}

impl OutputSpec {
    /// The choice for one optional section: the scene's value, or the writer's default.
    pub fn choice(&self, writer: &crate::pack::Writer) -> Result<Choice, String> {
        match self.sections.get(writer.key) {
            None => Ok(writer.scene_default),
            Some(value) => match Choice::parse(value) {
                Some(Choice::Auto) if !writer.accepts_auto => Err(format!("output.{}: expected true or false, got \"auto\"", writer.key)),
                Some(choice) => Ok(choice),
                None => Err(format!("output.{}: expected true, false{}, got {value}", writer.key, if writer.accepts_auto { " or \"auto\"" } else { "" })),
            },
        }
    }

    fn check(&self) -> Result<(), String> {
        for key in self.sections.keys() {
            let Some(writer) = crate::pack::OPTIONAL.iter().find(|w| w.key == key) else {
                let known: Vec<&str> = crate::pack::OPTIONAL.iter().map(|w| w.key).collect();
                return Err(format!("output.{key}: unknown key (known: encoding, basis, {})", known.join(", ")));
            };
            self.choice(writer)?;
        }
        Ok(())
    }

    /// The trajectory encoding chosen.
    pub fn encoding(&self) -> quaver::Encoding {
        match self.encoding {
            EncodingSpec::F32 => quaver::Encoding::F32,
            EncodingSpec::F16 => quaver::Encoding::F16,
            EncodingSpec::Fixed16 => quaver::Encoding::Fixed16,
        }
    }

    /// How to pack this scene's portrait in `encoding`.
    pub fn pack_options(&self, encoding: quaver::Encoding) -> PackOptions {
        let basis = match self.basis {
            BasisSpec::Vertex => crate::pack::BasisLayout::Vertex,
            BasisSpec::Blocked => crate::pack::BasisLayout::Blocked,
            BasisSpec::BlockedF16 => crate::pack::BasisLayout::BlockedF16,
        };
        let options = PackOptions::none().with_encoding(encoding).with_basis(basis);
        crate::pack::OPTIONAL.iter().fold(options, |o, w| o.choose(w.tag, self.choice(w).unwrap_or(w.scene_default)))
    }
}

/// `"+y"` and the like (case-insensitive).
fn parse_up(name: &str) -> Option<UpAxis> {
    UpAxis::ALL.into_iter().find(|u| u.name().eq_ignore_ascii_case(name.trim()))
}

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::new(a[0], a[1], a[2])
}

impl RegionSpec {
    /// Sizes positive, coordinates finite, a points region not empty.
    fn check(&self) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            RegionSpec::All => Ok(()),
            RegionSpec::Box { min, max } if finite(min) && finite(max) => Ok(()),
            RegionSpec::Sphere { center, radius } if finite(center) && *radius > 0.0 && radius.is_finite() => Ok(()),
            RegionSpec::Points { points, radius } if !points.is_empty() && points.iter().all(|p| finite(p)) && *radius > 0.0 && radius.is_finite() => Ok(()),
            RegionSpec::Points { points, .. } if points.is_empty() => Err("a points region needs at least one point".into()),
            _ => Err("its coordinates must be finite and its radius positive".into()),
        }
    }

    pub fn region(&self) -> Region {
        match self {
            RegionSpec::All => Region::All,
            RegionSpec::Box { min, max } => Region::Box { min: v3(*min), max: v3(*max) },
            RegionSpec::Sphere { center, radius } => Region::Sphere { center: v3(*center), radius: *radius },
            RegionSpec::Points { points, radius } => Region::Points { points: points.iter().copied().map(v3).collect(), radius: *radius },
        }
    }
}

/// A simulator and what the pipeline needs around it: how render vertices follow the
/// simulation vertices, the force each excitation switches on, the render triangles.
/// `Scene::build` makes one with the FEM; any other `Simulator` works the same way.
#[derive(Clone)]
pub struct Setup<S> {
    pub simulator: S,
    /// None: render vertices are the simulation vertices.
    pub embedding: Option<Embedding>,
    /// Force index (1-based into `scene.forces`, 0 = none) of each excitation.
    pub excitation_force: Vec<usize>,
    /// Render triangles: the surface's own, or the tet mesh's boundary faces (may be
    /// empty).
    pub triangles: Vec<[usize; 3]>,
    /// The render asset (scaled as the scene says), for a surface mesh: its attributes
    /// and materials go into the portrait.
    pub asset: Option<crate::asset::Asset>,
}

impl<S: Simulator> Setup<S> {
    /// Render-vertex positions of simulation-vertex positions `x`.
    pub fn render_positions(&self, x: &[DVec3]) -> Vec<DVec3> {
        match &self.embedding {
            Some(e) => e.apply(x),
            None => x.to_vec(),
        }
    }

    /// Render-vertex count.
    pub fn render_vertices(&self) -> usize {
        self.embedding.as_ref().map_or(self.simulator.vertex_count(), |e| e.corners.len())
    }
}

impl ExcitationSpec {
    /// The impulse I = m Δv on the vertices of its region (zero elsewhere), N·s.
    /// The impulse of this palette entry: its designer's Δv times its baked strength.
    pub fn impulse(&self, rest_positions: &[DVec3], masses: &[f64]) -> Vec<DVec3> {
        self.impulse_at(self.scale, rest_positions, masses)
    }

    /// The impulse at `strength` times the designer's Δv.
    pub fn impulse_at(&self, strength: f64, rest_positions: &[DVec3], masses: &[f64]) -> Vec<DVec3> {
        let region = self.region.region();
        let dv = v3(self.delta_velocity_m_s) * strength;
        let own = rest_positions.iter().zip(masses).map(|(p, &m)| if region.contains(p) { dv * m } else { DVec3::ZERO });
        let Some(mix) = &self.mix else { return own.collect() };
        let (other, other_dv) = (mix.other.0.region(), v3(mix.other.1) * strength);
        let w = mix.weight;
        own.zip(rest_positions.iter().zip(masses)).map(|(a, (p, &m))| (1.0 - w) * a + w * if other.contains(p) { other_dv * m } else { DVec3::ZERO }).collect()
    }
}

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
    fn expand_strengths(&mut self) -> Result<(), String> {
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
    fn expand_mixes(&mut self) -> Result<(), String> {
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

    /// The render asset of a surface scene (scaled as the scene says), files resolved
    /// relative to `base_dir`; `None` for the other meshes.
    pub fn asset(&self, base_dir: &Path) -> Result<Option<crate::asset::Asset>, Error> {
        let MeshSpec::Surface { path, scale, .. } = &self.mesh else { return Ok(None) };
        if !(*scale > 0.0 && scale.is_finite()) {
            return Err(Error::Setup(format!("mesh.scale = {scale}: must be positive")));
        }
        let mut loaded = crate::asset::load(&base_dir.join(path))?;
        loaded.primitives.iter_mut().flat_map(|p| p.positions.iter_mut()).for_each(|p| *p *= *scale);
        Ok(Some(loaded))
    }

    /// The up axis: `[simulation] up`, else the mesh's convention (a glTF's +Y by its
    /// specification, an OBJ's +Y as DCC tools export it), else +Z (the generated meshes).
    pub fn up(&self) -> UpAxis {
        if let Some(up) = self.simulation.up.as_deref().and_then(parse_up) {
            return up;
        }
        self.asset_up().map_or(UpAxis::PosZ, |(up, _)| up)
    }

    /// The mesh file's own up axis and why, for a surface asset.
    fn asset_up(&self) -> Option<(UpAxis, &'static str)> {
        let MeshSpec::Surface { path, .. } = &self.mesh else { return None };
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("gltf" | "glb") => Some((UpAxis::PosY, "glTF's +Y up, by its specification")),
            Some("obj") => Some((UpAxis::PosY, "OBJ's +Y up, as DCC tools export it")),
            _ => None,
        }
    }

    /// Gravity: `[simulation] gravity_m_s2`, else standard gravity against `up`.
    pub fn gravity_m_s2(&self) -> [f64; 3] {
        self.simulation.gravity_m_s2.unwrap_or_else(|| self.up().vector().map(|x| 0.0 - STANDARD_GRAVITY_M_S2 * x as f64))
    }

    /// One line on the up axis and gravity the bake uses and where they come from.
    pub fn up_and_gravity(&self) -> String {
        let up = self.up();
        let why = match (&self.simulation.up, self.asset_up()) {
            (Some(_), _) => "[simulation] up",
            (None, Some((_, why))) => why,
            (None, None) => "the default for generated and tet meshes",
        };
        let g = self.gravity_m_s2();
        let source = if self.simulation.gravity_m_s2.is_some() { "[simulation] gravity_m_s2" } else { "standard gravity against up" };
        format!("up {} ({why}); gravity [{}, {}, {}] m/s² ({source})", up.name(), g[0], g[1], g[2])
    }

    /// A warning when gravity, set in the scene, does not pull against the up axis.
    pub fn up_warning(&self) -> Option<String> {
        let g = v3(self.simulation.gravity_m_s2?);
        let [x, y, z] = self.up().vector();
        let up = DVec3::new(x as f64, y as f64, z as f64);
        if g.length() == 0.0 || g.normalize().dot(-up) > 1.0 - 1e-9 {
            return None;
        }
        let why = match (&self.simulation.up, self.asset_up()) {
            (Some(_), _) => "set by [simulation] up".to_string(),
            (None, Some((_, why))) => why.to_string(),
            (None, None) => "the default".to_string(),
        };
        Some(format!(
            "warning: gravity_m_s2 = [{}, {}, {}] does not pull against up = {} ({why}); the viewer, the glTF export and the engine components stand the body on that up: set [simulation] up or gravity_m_s2 so they agree",
            g.x,
            g.y,
            g.z,
            self.up().name()
        ))
    }

    /// The static obstacles, as the simulator and the transfer's ray casts see them.
    pub fn obstacle_shapes(&self) -> Vec<Obstacle> {
        self.obstacles
            .iter()
            .map(|o| match o {
                ObstacleSpec::Plane { point, normal } => Obstacle::Plane { point: v3(*point), normal: v3(*normal) },
                ObstacleSpec::Sphere { center, radius } => Obstacle::Sphere { center: v3(*center), radius: *radius },
                ObstacleSpec::Box { min, max } => Obstacle::Box { min: v3(*min), max: v3(*max) },
            })
            .collect()
    }

    /// Builds the mesh (files resolved relative to `base_dir`) and the simulator.
    pub fn build(&self, base_dir: &Path) -> Result<Setup<FemSimulator>, Error> {
        let mut asset = None;
        let (mesh, embedding, triangles): (TetMesh, Option<Embedding>, Option<Vec<[usize; 3]>>) = match &self.mesh {
            MeshSpec::Beam { length_m, width_m, height_m, cells_through } => (generate::beam(*length_m, *width_m, *height_m, *cells_through), None, None),
            MeshSpec::Plant { height_m, branches, cell_m } => (generate::plant(*height_m, *branches, *cell_m), None, None),
            MeshSpec::Surface { path, cell_m, .. } => {
                let loaded = self.asset(base_dir)?.ok_or_else(|| Error::Setup("a surface scene without an asset".into()))?;
                let surface = loaded.surface();
                let file = base_dir.join(path);
                let (mesh, embedding) = meshio::embed_surface(&surface, *cell_m).map_err(|e| Error::Setup(format!("mesh.path {}: {e}", file.display())))?;
                asset = Some(loaded);
                (mesh, Some(embedding), Some(surface.triangles))
            }
            MeshSpec::Tets { path, scale } => {
                let file = base_dir.join(path);
                let ext = file.extension().and_then(|e| e.to_str()).unwrap_or("");
                let mut mesh = match ext {
                    "msh" => meshio::load_msh(&file),
                    "node" => meshio::load_tetgen(&file),
                    _ => return Err(Error::Setup(format!("mesh.path {}: expected .msh or .node", file.display()))),
                }?;
                mesh.positions.iter_mut().for_each(|p| *p *= *scale);
                (mesh, None, None)
            }
        };
        let m = &self.material;
        let model = match m.model {
            ModelSpec::StableNeoHookean => Model::StableNeoHookean,
            ModelSpec::Corotational => Model::Corotational,
        };
        let material = Material::new(model, m.youngs_modulus_pa, m.poisson_ratio).map_err(|e| Error::Setup(format!("material: {e}")))?;
        let mut config = SimConfig::new(material, m.density_kg_m3, self.simulation.dt_s);
        config.gravity_m_s2 = v3(self.gravity_m_s2());
        config.mass_damping_per_s = m.mass_damping_per_s;
        config.stiffness_damping_s = m.stiffness_damping_s;
        config.contact_distance_m = self.simulation.contact_distance_m;
        config.fixed = self.fixed.iter().map(RegionSpec::region).collect();
        config.obstacles = self.obstacle_shapes();
        config.forces = self.forces.iter().map(|f| ForceField { region: f.region.region(), acceleration_m_s2: v3(f.acceleration_m_s2) }).collect();
        let excitation_force = (0..self.excitations.len()).map(|e| self.force_index(e)).collect();
        let triangles = triangles.unwrap_or_else(|| mesh.boundary_faces());
        let simulator = FemSimulator::new(mesh, config).map_err(Error::Setup)?;
        Ok(Setup { simulator, embedding, excitation_force, triangles, asset })
    }
}
