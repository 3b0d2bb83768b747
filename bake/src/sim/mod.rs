//! The offline simulator: nonlinear tetrahedral FEM integrated by backward Euler, behind
//! the small [`Simulator`] interface the bake pipeline drives (so another simulator can be
//! plugged in later).

pub mod elements;
pub mod fem;
pub mod generate;
pub mod material;
pub mod mesh;
pub mod meshio;
pub mod obstacle;
pub mod sparse;
pub mod subspace;

use nalgebra::Vector3;

pub use fem::{FemSimulator, SimConfig, StepReport};

/// Why a step failed; the simulator's state is left as it was before the step.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// Newton did not reach the tolerance within the iteration limit.
    NoConvergence { iterations: usize, step_m: f64, tolerance_m: f64 },
    /// A non-finite value appeared (from input such as a NaN impulse, or overflow).
    NotFinite(&'static str),
    /// The linear solver failed even after regularisation.
    Solver(String),
    /// An argument is out of range (a force index, an impulse of the wrong length).
    InvalidInput(String),
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::NoConvergence { iterations, step_m, tolerance_m } => write!(
                f,
                "Newton did not converge: after {iterations} iterations the update is {step_m:.3e} m (tolerance {tolerance_m:.3e} m); reduce dt or the impulse, or look for a part that is barely attached"
            ),
            SimError::NotFinite(what) => write!(f, "non-finite value in {what}"),
            SimError::Solver(e) => write!(f, "linear solver failed: {e}"),
            SimError::InvalidInput(e) => write!(f, "invalid input: {e}"),
        }
    }
}

impl std::error::Error for SimError {}

/// What the bake pipeline needs of a simulator.
pub trait Simulator {
    fn vertex_count(&self) -> usize;
    fn rest_positions(&self) -> &[Vector3<f64>];
    fn positions(&self) -> &[Vector3<f64>];
    fn velocities(&self) -> &[Vector3<f64>];
    /// Lumped vertex masses in kg (the metric of the reduction).
    fn masses(&self) -> &[f64];
    fn dt_s(&self) -> f64;
    fn set_state(&mut self, positions: &[Vector3<f64>], velocities: &[Vector3<f64>]) -> Result<(), SimError>;
    /// Instantaneous impulse (N·s per vertex): v += M⁻¹ I. Fixed vertices ignore it.
    fn apply_impulse(&mut self, impulse: &[Vector3<f64>]) -> Result<(), SimError>;
    /// Switches the persistent force field (0 = none beyond gravity).
    fn set_force(&mut self, force: usize) -> Result<(), SimError>;
    /// Advances one time step.
    fn step(&mut self) -> Result<StepReport, SimError>;
}
