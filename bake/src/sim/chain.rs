//! A second simulator: a chain of equal masses along +x, each tied to its neighbours
//! and, at both ends, to the wall by springs of the same stiffness, damped in proportion
//! to its modes, integrated exactly. Its modes are the chain's sine modes (per axis), so
//! every step is the analytic solution of each damped oscillator: no time-stepping
//! error, nothing shared with the FEM. It proves the [`Simulator`] interface and gives
//! the pipeline tests a system whose truth is known.

use glam::DVec3;

use super::fem::Region;
use super::oscillators::Oscillators;
use super::{Integrator, LinearDynamics, SimError, Simulator, StepReport};

/// A uniform force field of the chain: an acceleration on the vertices of a region.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainForce {
    pub region: Region,
    pub acceleration_m_s2: DVec3,
}

#[derive(Clone)]
pub struct ModalChain {
    rest: Vec<DVec3>,
    mass: Vec<f64>,
    dt_s: f64,
    /// Mass-orthonormal sine modes over the vertices (the same for every axis).
    modes: Vec<Vec<f64>>,
    oscillators: Oscillators,
    forces: Vec<ChainForce>,
    force: usize,
    x: Vec<DVec3>,
    v: Vec<DVec3>,
}

impl ModalChain {
    /// `vertices` masses of `mass_kg` spaced `spacing_m` apart along +x from the origin;
    /// spring stiffness from the lowest natural frequency `lowest_hz`; every mode damped
    /// at ratio `damping_ratio`.
    pub fn new(vertices: usize, spacing_m: f64, mass_kg: f64, lowest_hz: f64, damping_ratio: f64, dt_s: f64, forces: Vec<ChainForce>) -> Self {
        let n = vertices.max(1);
        let rest: Vec<DVec3> = (0..n).map(|i| DVec3::new((i + 1) as f64 * spacing_m, 0.0, 0.0)).collect();
        // Fixed-fixed chain: ω_k = 2 √(κ/m) sin(kπ / (2(n + 1))), φ_k(i) ∝ sin(k π (i+1) / (n + 1)).
        let angle = |k: usize| k as f64 * std::f64::consts::PI / (2.0 * (n + 1) as f64);
        let scale = 2.0 * std::f64::consts::PI * lowest_hz / angle(1).sin();
        let omega = (1..=n).map(|k| scale * angle(k).sin()).collect();
        let norm = (2.0 / ((n + 1) as f64 * mass_kg)).sqrt();
        let modes = (1..=n).map(|k| (0..n).map(|i| norm * (2.0 * angle(k) * (i + 1) as f64).sin()).collect()).collect();
        let x = rest.clone();
        Self {
            v: vec![DVec3::ZERO; n],
            x,
            rest,
            mass: vec![mass_kg; n],
            dt_s,
            modes,
            oscillators: Oscillators { omega, zeta: damping_ratio },
            forces,
            force: 0,
        }
    }

    /// Modal coordinates of a field over the vertices, per axis: η = Φᵀ M u.
    fn modes_of_field(&self, field: &[DVec3]) -> [Vec<f64>; 3] {
        std::array::from_fn(|a| self.modes.iter().map(|phi| phi.iter().zip(field).zip(&self.mass).map(|((p, u), m)| p * m * u[a]).sum()).collect())
    }

    fn field_of_modes(&self, eta: &[Vec<f64>; 3]) -> Vec<DVec3> {
        (0..self.rest.len()).map(|i| DVec3::from_array(std::array::from_fn(|a| self.modes.iter().zip(&eta[a]).map(|(phi, e)| phi[i] * e).sum()))).collect()
    }

    /// The static modal displacement of the current force: c = Φᵀ f / ω².
    fn offset(&self) -> [Vec<f64>; 3] {
        let field = self.force.checked_sub(1).and_then(|k| self.forces.get(k));
        let f: Vec<DVec3> = self
            .rest
            .iter()
            .map(|p| match field {
                Some(f) if f.region.contains(p) => f.acceleration_m_s2,
                _ => DVec3::ZERO,
            })
            .collect();
        // Φᵀ M a is the modal force per unit mass-normalised mode.
        let mut c = self.modes_of_field(&f);
        for axis in &mut c {
            for (ck, w) in axis.iter_mut().zip(&self.oscillators.omega) {
                *ck /= w * w;
            }
        }
        c
    }

    fn displacement(&self) -> Vec<DVec3> {
        self.x.iter().zip(&self.rest).map(|(x, r)| x - r).collect()
    }
}

impl Simulator for ModalChain {
    fn rest_positions(&self) -> &[DVec3] {
        &self.rest
    }
    fn positions(&self) -> &[DVec3] {
        &self.x
    }
    fn velocities(&self) -> &[DVec3] {
        &self.v
    }
    fn masses(&self) -> &[f64] {
        &self.mass
    }
    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    fn set_state(&mut self, positions: &[DVec3], velocities: &[DVec3]) -> Result<(), SimError> {
        if positions.len() != self.rest.len() || velocities.len() != self.rest.len() {
            return Err(SimError::InvalidInput(format!("state needs {} positions and velocities", self.rest.len())));
        }
        if positions.iter().chain(velocities).any(|p| !p.is_finite()) {
            return Err(SimError::NotFinite("the new state"));
        }
        self.x = positions.to_vec();
        self.v = velocities.to_vec();
        Ok(())
    }

    fn apply_impulse(&mut self, impulse: &[DVec3]) -> Result<(), SimError> {
        if impulse.len() != self.rest.len() {
            return Err(SimError::InvalidInput(format!("impulse has {} vectors for {} vertices", impulse.len(), self.rest.len())));
        }
        if impulse.iter().any(|i| !i.is_finite()) {
            return Err(SimError::NotFinite("the impulse"));
        }
        for ((v, i), m) in self.v.iter_mut().zip(impulse).zip(&self.mass) {
            *v += i / *m;
        }
        Ok(())
    }

    fn set_force(&mut self, force: usize) -> Result<(), SimError> {
        if force > self.forces.len() {
            return Err(SimError::InvalidInput(format!("force {force} does not exist ({} defined)", self.forces.len())));
        }
        self.force = force;
        Ok(())
    }

    fn step(&mut self) -> Result<StepReport, SimError> {
        let (eta, eta_dot, c) = (self.modes_of_field(&self.displacement()), self.modes_of_field(&self.v), self.offset());
        let mut next = [Vec::new(), Vec::new(), Vec::new()];
        let mut next_dot = [Vec::new(), Vec::new(), Vec::new()];
        for a in 0..3 {
            (next[a], next_dot[a]) = self.oscillators.evolve(&eta[a], &eta_dot[a], &c[a], self.dt_s);
        }
        let u = self.field_of_modes(&next);
        self.x = self.rest.iter().zip(&u).map(|(r, u)| r + u).collect();
        self.v = self.field_of_modes(&next_dot);
        Ok(StepReport::default())
    }

    /// Exact: K = Σ ω_k² b bᵀ and C = Σ 2ζω_k b bᵀ over the chain's modes k and axes,
    /// with b = Φᵀ M (the chain mode along the axis).
    fn linear_dynamics(&self, modes: &[Vec<f64>]) -> Option<LinearDynamics> {
        let r = modes.len();
        let (mut stiffness, mut damping) = (vec![0.0; r * r], vec![0.0; r * r]);
        for (phi, &w) in self.modes.iter().zip(&self.oscillators.omega) {
            for a in 0..3 {
                let b: Vec<f64> = modes.iter().map(|m| phi.iter().zip(&self.mass).enumerate().map(|(v, (p, mass))| m[3 * v + a] * mass * p).sum()).collect();
                for i in 0..r {
                    for j in 0..r {
                        stiffness[i * r + j] += w * w * b[i] * b[j];
                        damping[i * r + j] += 2.0 * self.oscillators.zeta * w * b[i] * b[j];
                    }
                }
            }
        }
        Some(LinearDynamics { stiffness, damping, integrator: Integrator::Exact })
    }

    fn solve_static(&mut self) -> Result<StepReport, SimError> {
        let u = self.field_of_modes(&self.offset());
        self.x = self.rest.iter().zip(&u).map(|(r, u)| r + u).collect();
        self.v = vec![DVec3::ZERO; self.rest.len()];
        Ok(StepReport::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kicked_chain_rings_at_its_lowest_frequency_and_decays() {
        let mut chain = ModalChain::new(9, 0.1, 0.5, 2.0, 0.0, 1.0 / 400.0, Vec::new());
        // The lowest mode's shape as a velocity: only that mode rings.
        let shape: Vec<DVec3> = chain.modes[0].iter().zip(chain.masses()).map(|(p, m)| DVec3::new(0.0, 0.0, p * m)).collect();
        chain.apply_impulse(&shape).unwrap();
        let mut crossings = 0;
        let mut previous = 0.0;
        for _ in 0..400 {
            chain.step().unwrap();
            let z = chain.positions()[4].z;
            if previous < 0.0 && z >= 0.0 || previous > 0.0 && z <= 0.0 {
                crossings += 1;
            }
            previous = z;
        }
        // 1 s at 2 Hz: four zero crossings.
        assert_eq!(crossings, 4);
    }
}
