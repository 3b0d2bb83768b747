//! From a scene to a simulator: the mesh and its render asset, the up axis and gravity,
//! obstacles, regions and forces: the `Setup` the pipeline runs.

use std::path::Path;

use glam::DVec3;
use quaver::sections::meta::UpAxis;

use super::schema::{parse_up, v3, MeshSpec, ModelSpec, ObstacleSpec, RegionSpec, STANDARD_GRAVITY_M_S2};
use super::Scene;
use crate::error::Error;
use crate::sim::fem::ForceField;
use crate::sim::material::{Material, Model};
use crate::sim::mesh::TetMesh;
use crate::sim::meshio::{self, Embedding};
use crate::sim::obstacle::Obstacle;
use crate::sim::{generate, FemSimulator, SimConfig, Simulator};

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

impl Scene {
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
                self.check_obstacles_clear(&surface.positions, &mesh.positions, *cell_m)?;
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

    /// Every obstacle outside the simulation lattice, said in the asset's terms when it is
    /// not: whether the obstacle cuts the asset itself, or only the lattice's cells that
    /// stick out past its surface, and how far to move it.
    fn check_obstacles_clear(&self, asset: &[DVec3], lattice: &[DVec3], cell_m: f64) -> Result<(), Error> {
        for (i, (spec, shape)) in self.obstacles.iter().zip(self.obstacle_shapes()).enumerate() {
            let depth = lattice.iter().map(|p| -shape.distance(p).0).fold(f64::NEG_INFINITY, f64::max);
            if depth < 0.0 {
                continue;
            }
            let (nearest, clearance) = asset.iter().enumerate().map(|(v, p)| (v, shape.distance(p).0)).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 0.0));
            let what = format!("obstacles[{i}] ({})", spec.describe());
            let message = if clearance <= 0.0 {
                let inside = asset.iter().filter(|p| shape.distance(p).0 <= 0.0).count();
                let p = asset[nearest];
                format!(
                    "{what} cuts into the asset itself: {inside} of its {} vertices are inside it, the deepest (vertex {nearest} at ({:.3}, {:.3}, {:.3})) by {:.3} m. Move the obstacle off the asset by at least {:.3} m; the body must start outside every obstacle",
                    asset.len(),
                    p.x,
                    p.y,
                    p.z,
                    -clearance,
                    -clearance + 0.5 * cell_m
                )
            } else {
                format!(
                    "{what} clears the asset by {clearance:.3} m, but the simulation lattice (mesh.cell_m = {cell_m}) reaches {depth:.3} m into it: the lattice's cells stick out past the asset's surface by up to a cell. Move the obstacle at least {:.3} m farther from the asset, clamp that part of the asset (a [[fixed]] region), or make mesh.cell_m smaller",
                    depth + 0.1 * cell_m
                )
            };
            return Err(Error::Setup(message));
        }
        Ok(())
    }
}
