//! The offline simulators, behind the [`Simulator`] interface that sampling, the bake
//! setup and eval drive: the nonlinear tetrahedral FEM integrated by backward Euler
//! (`fem`), and an exactly integrated linear chain (`chain`) that proves the interface
//! and keeps the pipeline's tests independent of the FEM.

pub mod chain;
pub mod cubature;
pub mod elements;
pub mod fem;
pub mod generate;
pub mod material;
pub mod mesh;
pub mod meshio;
pub mod obstacle;
pub mod oscillators;
pub mod sparse;
pub mod subspace;
pub mod svd3;

use glam::DVec3;

pub use fem::{FemSimulator, SimConfig};

/// The unit tests' random numbers, uniform in [−1, 1): the same sequence from the same
/// seed on every target (a 64-bit LCG with Knuth's MMIX constants, top 53 bits).
#[cfg(test)]
pub(crate) fn test_uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// What one step or static solve took.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepReport {
    pub newton_iterations: usize,
    pub line_search_halvings: usize,
    /// Factorisations that needed a diagonal shift before they succeeded.
    pub regularised_factorizations: usize,
    /// Newton directions replaced by a gradient step because no factorisation succeeded.
    pub gradient_fallbacks: usize,
    /// Steps with the last iteration's factor near the solution (no new factorisation).
    pub chord_steps: usize,
    /// Numeric factorisations of the full Newton matrix (regularised retries included).
    pub factorizations: usize,
    /// Conjugate-gradient iterations preconditioned with an earlier factor (each a
    /// triangular solve and a matrix product), the ones that gave up included.
    pub inner_iterations: usize,
}

/// The work of two solves, one after the other: every count added.
impl std::ops::AddAssign for StepReport {
    fn add_assign(&mut self, o: Self) {
        self.newton_iterations += o.newton_iterations;
        self.line_search_halvings += o.line_search_halvings;
        self.regularised_factorizations += o.regularised_factorizations;
        self.gradient_fallbacks += o.gradient_fallbacks;
        self.chord_steps += o.chord_steps;
        self.factorizations += o.factorizations;
        self.inner_iterations += o.inner_iterations;
    }
}

/// Seconds a simulator's Newton solves spent in each part of their iterations: what its
/// steps cost besides the factorisation (`Simulator::take_timings`; the bake report and
/// `benches/sim_step.rs` print them). Timing them costs a clock read per part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// The gradient and Hessian: element terms, their scatter into the pattern, and the
    /// per-vertex inertia, load and contact terms.
    pub assembly_s: f64,
    /// Numeric Cholesky factorisations of the full Newton system (regularised retries
    /// included; a reduced step's small solve counts in none of these).
    pub factorization_s: f64,
    /// Triangular solves with those factors.
    pub solve_s: f64,
    /// The line search's energies at its trial points.
    pub line_search_s: f64,
    /// Chord steps near the solution (a gradient and a solve each).
    pub chord_s: f64,
    /// Newton directions by conjugate gradients with an earlier factor.
    pub inner_s: f64,
    /// Stiffness damping's elastic Hessian at the start of each step (taken from the
    /// last iteration, or assembled anew).
    pub damping_s: f64,
}

impl Timings {
    /// All the parts together.
    pub fn total_s(&self) -> f64 {
        self.assembly_s + self.factorization_s + self.solve_s + self.line_search_s + self.chord_s + self.inner_s + self.damping_s
    }
}

impl std::ops::AddAssign for Timings {
    fn add_assign(&mut self, o: Self) {
        self.assembly_s += o.assembly_s;
        self.factorization_s += o.factorization_s;
        self.solve_s += o.solve_s;
        self.line_search_s += o.line_search_s;
        self.chord_s += o.chord_s;
        self.inner_s += o.inner_s;
        self.damping_s += o.damping_s;
    }
}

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

/// The simulator's dynamics linearised about its current state and restricted to a
/// mass-orthonormal basis Φ: q̈ = −K q − C q̇, with K = Φᵀ (∂f/∂x) Φ and C the damping,
/// both symmetric r × r (row-major), and how the simulator integrates them in time.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearDynamics {
    pub stiffness: Vec<f64>,
    pub damping: Vec<f64>,
    pub integrator: Integrator,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// The analytic solution (no time-stepping error).
    Exact,
    /// Backward Euler with this step, damping evaluated at the start of the step.
    BackwardEuler { dt_s: f64 },
}

/// What the bake pipeline needs of a simulator: a state of vertex positions and
/// velocities it can set, kick, advance by its time step and relax to equilibrium.
/// Cloning gives an independent simulator (walks run on clones in parallel).
pub trait Simulator: Clone + Send + Sync {
    fn vertex_count(&self) -> usize {
        self.rest_positions().len()
    }
    fn rest_positions(&self) -> &[DVec3];
    fn positions(&self) -> &[DVec3];
    fn velocities(&self) -> &[DVec3];
    /// Lumped vertex masses in kg (the metric of the reduction).
    fn masses(&self) -> &[f64];
    fn dt_s(&self) -> f64;
    fn set_state(&mut self, positions: &[DVec3], velocities: &[DVec3]) -> Result<(), SimError>;
    /// Instantaneous impulse (N·s per vertex): v += M⁻¹ I. Fixed vertices ignore it.
    fn apply_impulse(&mut self, impulse: &[DVec3]) -> Result<(), SimError>;
    /// Switches the persistent force field (0 = none beyond gravity).
    fn set_force(&mut self, force: usize) -> Result<(), SimError>;
    /// Advances one time step.
    fn step(&mut self) -> Result<StepReport, SimError>;
    /// Static equilibrium under the current force, from the current positions; the
    /// velocities become zero.
    fn solve_static(&mut self) -> Result<StepReport, SimError>;
    /// The time its solves spent in each part since it was made or last asked (a clone
    /// keeps the original's); zero for a simulator that does not time them.
    fn take_timings(&mut self) -> Timings {
        Timings::default()
    }
    /// Diagonal of the rest shape's bounding box, m: the scale of rest tolerances.
    fn extent_m(&self) -> f64 {
        let (lo, hi) =
            self.rest_positions().iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        if self.rest_positions().is_empty() {
            0.0
        } else {
            (hi - lo).length()
        }
    }
    /// What it simulates, in a few words for reports ("930 tets, 312 vertices").
    fn summary(&self) -> String {
        format!("{} vertices", self.vertex_count())
    }
    /// True when some vertex touches an obstacle now (for the bake report only).
    fn in_contact(&self) -> bool {
        false
    }
    /// The dynamics linearised about the current state in the mass-orthonormal `modes`
    /// (3 per vertex each), for the portrait's mismatch transport; `None` when the
    /// simulator cannot say (playback then fades mismatches instead).
    fn linear_dynamics(&self, modes: &[Vec<f64>]) -> Option<LinearDynamics> {
        let _ = modes;
        None
    }
}
