//! # vlm-core — unsteady vortex-ring lattice (Katz & Plotkin, Low-Speed Aerodynamics, ch. 12–13)
//!
//! The flow half of corofsi, in pure Rust (no Python). The pipeline, per time step:
//!
//! 1. [`lattice`]: vortex rings on a structured grid of corner points (the deformed surface, passed in
//!    every step); collocation points and normals.
//! 2. [`biot_savart`]: induced velocity of straight vortex segments, regularised.
//! 3. [`influence`]: the influence matrix of the bound rings on the collocation points, factorised once
//!    per geometry ([`ring_grid`]: its kernel on the ring grid, rebuilt every step on a deforming
//!    surface, and the bound velocities of the loads).
//! 4. [`wake`]: shed the trailing-edge row (Kutta condition), convect the wake.
//! 5. [`loads`]: Kutta–Joukowski and unsteady pressure loads, coefficients.
//! 6. [`unsteady`]: the solver that runs 1–5 per time step on a moving, deforming surface
//!    (`UnsteadyVlm::step`), or once for the steady flow (`UnsteadyVlm::solve_steady`).
//! 7. [`linear`]: the same lattice linearised about the flat surface at rest: generalised
//!    aerodynamic forces of structural modes at a complex frequency, in discrete time (the
//!    time march's recurrences, z = e^{sΔt}) or continuous time — the aerodynamics of linear flutter.

pub mod biot_savart;
pub mod error;
pub mod influence;
pub mod lattice;
pub mod linear;
pub mod loads;
pub mod ring_grid;
pub mod unsteady;
pub mod wake;

pub use error::VlmError;
pub use lattice::Lattice;
pub use unsteady::{Coefficients, FlowConfig, StepProfile, UnsteadyVlm};
