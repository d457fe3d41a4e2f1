//! Modal analysis of the linearised system (nalgebra): the generalised symmetric eigenproblem
//! K φ = ω² M φ at the mean mesh stiffness, each mode's strain-energy fractions per element
//! (the mesh's decides which modes the mesh excites) and its modal damping ratio.

use super::system::{Dof, Element, SystemModel};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::Serialize;
use std::f64::consts::PI;

/// One undamped natural mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency \[Hz\].
    pub frequency_hz: f64,
    /// Fraction of the mode's strain energy stored in the mesh spring (0..=1).
    pub mesh_energy_fraction: f64,
    /// Strain-energy fraction of every element, in [`SystemModel::elements`] order.
    pub energy_fractions: Vec<(Element, f64)>,
    /// Modal damping ratio φᵀCφ / (2ω φᵀMφ) (the damping matrix projected on the mode).
    pub damping_ratio: f64,
    /// Mode shape over the free physical coordinates (largest |component| = 1).
    pub shape: Vec<(Dof, f64)>,
}

/// The modes of a system, in increasing frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModalAnalysis {
    /// The free physical coordinates (those with a finite inertia).
    pub dofs: Vec<Dof>,
    /// Mass matrix over them.
    #[serde(skip)]
    pub mass: DMatrix<f64>,
    /// Stiffness matrix over them (at k_m).
    #[serde(skip)]
    pub stiffness: DMatrix<f64>,
    /// Rigid-body modes found (ω = 0: no coordinate fixed by an infinite inertia).
    pub rigid_body_modes: usize,
    /// The elastic modes.
    pub modes: Vec<Mode>,
}

impl ModalAnalysis {
    /// The mode with the largest mesh energy fraction (the meshing resonance).
    pub fn mesh_dominant(&self) -> &Mode {
        self.modes
            .iter()
            .max_by(|a, b| a.mesh_energy_fraction.total_cmp(&b.mesh_energy_fraction))
            .expect("a system has at least the mesh mode")
    }

    /// Modes whose mesh energy fraction is at least `threshold`.
    pub fn mesh_modes(&self, threshold: f64) -> impl Iterator<Item = &Mode> {
        self.modes
            .iter()
            .filter(move |m| m.mesh_energy_fraction >= threshold)
    }
}

/// Solves the generalised eigenproblem of `sys` over its free coordinates (infinite inertias
/// are fixed): M^{-1/2} K M^{-1/2} z = ω² z, φ = M^{-1/2} z.
pub fn modal_analysis(sys: &SystemModel) -> ModalAnalysis {
    let free: Vec<usize> = (0..sys.dofs.len())
        .filter(|&i| sys.masses[i].is_finite())
        .collect();
    let pick =
        |a: &DMatrix<f64>| DMatrix::from_fn(free.len(), free.len(), |i, j| a[(free[i], free[j])]);
    let m = pick(&sys.mass_matrix());
    let k = pick(&sys.stiffness_matrix());
    let c = pick(&sys.damping_matrix());
    let s = DVector::from_iterator(free.len(), (0..free.len()).map(|i| 1.0 / m[(i, i)].sqrt()));
    let a = DMatrix::from_fn(free.len(), free.len(), |i, j| s[i] * k[(i, j)] * s[j]);
    let eig = SymmetricEigen::new(a);
    let scale = eig.eigenvalues.iter().fold(0.0f64, |x, &l| x.max(l.abs()));
    let mut rigid = 0;
    let mut modes = Vec::new();
    for (n, &lambda) in eig.eigenvalues.iter().enumerate() {
        if lambda <= 1e-10 * scale {
            rigid += 1;
            continue;
        }
        let w = lambda.sqrt();
        let phi = DVector::from_iterator(
            free.len(),
            (0..free.len()).map(|i| s[i] * eig.eigenvectors[(i, n)]),
        );
        // Element deformations r = B φ over all coordinates (fixed ones are 0).
        let mut full = vec![0.0; sys.dofs.len()];
        for (i, &f) in free.iter().enumerate() {
            full[f] = phi[i];
        }
        let energies: Vec<f64> = sys
            .elements
            .iter()
            .zip(&sys.b)
            .map(|(el, row)| {
                let r: f64 = row.iter().zip(&full).map(|(b, u)| b * u).sum();
                el.stiffness * r * r
            })
            .collect();
        let total: f64 = energies.iter().sum();
        let fractions: Vec<(Element, f64)> = sys
            .elements
            .iter()
            .zip(&energies)
            .map(|(el, e)| (el.element, e / total))
            .collect();
        let phi_m = (phi.transpose() * &m * &phi)[(0, 0)];
        let phi_c = (phi.transpose() * &c * &phi)[(0, 0)];
        let big = phi
            .iter()
            .fold(0.0f64, |x, &v| if v.abs() > x.abs() { v } else { x });
        modes.push(Mode {
            frequency_hz: w / (2.0 * PI),
            mesh_energy_fraction: fractions[0].1,
            energy_fractions: fractions,
            damping_ratio: phi_c / (2.0 * w * phi_m),
            shape: free
                .iter()
                .zip(phi.iter())
                .map(|(&i, &v)| (sys.dofs[i], v / big))
                .collect(),
        });
    }
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    ModalAnalysis {
        dofs: free.iter().map(|&i| sys.dofs[i]).collect(),
        mass: m,
        stiffness: k,
        rigid_body_modes: rigid,
        modes,
    }
}
