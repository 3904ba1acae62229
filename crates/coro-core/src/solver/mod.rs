//! Solvers: linear statics, modal analysis, Newton-Raphson and arc length.
//!
//! - [`anderson`]: Anderson acceleration of modified Newton's stale-tangent iterations;
//! - [`linear`]: sparse Cholesky (symbolic analysis once per pattern, numeric refactorisation reused) for
//!   linear statics, plus a sparse LU wrapper for non-symmetric systems;
//! - [`modal`]: K x = ω² M x with mass-normalised modes (dense reduction or shift-invert Lanczos);
//! - [`newton`]: load-stepped Newton–Raphson and arc length for the corotational model;
//! - [`lu`]: the unpivoted supernodal sparse LU on the Cholesky structure that every nonlinear solve
//!   (statics and both time integrators) factorises its tangent with, and [`ordering`], its
//!   nested-dissection ordering of the node graph.

/// `Σ aᵢ bᵢ`, summed in order (the solvers', the corrector's and the accelerator's products).
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `‖a‖₂` (as [`dot`]).
pub(crate) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

pub mod anderson;
pub mod linear;
pub mod lu;
pub mod modal;
pub mod newton;
pub mod ordering;
