//! The scene file's tables as serde reads them: every key, its default, and the small
//! conversions (regions, up axes, output choices) a table knows how to make.

use std::collections::BTreeMap;
use std::path::PathBuf;

use glam::DVec3;
use quaver::sections::meta::UpAxis;
use serde::Deserialize;

use crate::pack::{Choice, PackOptions};
use crate::sim::fem::Region;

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

pub(super) fn one() -> f64 {
    1.0
}

/// A strength as a short name suffix: up to three significant decimals.
pub(super) fn format_strength(s: f64) -> String {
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

impl ObstacleSpec {
    /// The obstacle as its scene table says it, for messages.
    pub fn describe(&self) -> String {
        let v = |a: &[f64; 3]| format!("[{}, {}, {}]", a[0], a[1], a[2]);
        match self {
            ObstacleSpec::Plane { point, normal } => format!("the plane through {} facing {}", v(point), v(normal)),
            ObstacleSpec::Sphere { center, radius } => format!("the sphere at {} of radius {radius} m", v(center)),
            ObstacleSpec::Box { min, max } => format!("the box from {} to {}", v(min), v(max)),
        }
    }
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

    pub(super) fn check(&self) -> Result<(), String> {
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
pub(super) fn parse_up(name: &str) -> Option<UpAxis> {
    UpAxis::ALL.into_iter().find(|u| u.name().eq_ignore_ascii_case(name.trim()))
}

pub(super) fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::new(a[0], a[1], a[2])
}

impl RegionSpec {
    /// Sizes positive, coordinates finite, a points region not empty.
    pub(super) fn check(&self) -> Result<(), String> {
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
