//! Time of one step of the energy-conserving scheme (paper eqs. 4–14) on the demo's structure: an
//! 8 × 8 cantilevered plate, modified Newton, a load that changes every step (as the flow's does).
//!
//! `cargo run --release -p coro-core --example dynamics_breakdown [steps]`

use std::time::Instant;

use coro_core::dynamics::{Dynamics, DynamicsOptions, Scheme};
use coro_core::loads::LoadCase;
use coro_core::problems::clamped_square_plate;
use coro_core::solver::newton::NonlinearSystem;

fn main() {
    let steps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let (model, fixed) = clamped_square_plate(8).unwrap();
    let sys = NonlinearSystem::new(model.clone(), &fixed).unwrap();
    let mut opts = DynamicsOptions::new(1.0e-3);
    opts.modified_newton = true;
    let mut d = Dynamics::new(sys, Scheme::EnergyConserving, opts).unwrap();
    let n = model.n_nodes();
    let mut iterations = 0;
    let t0 = Instant::now();
    for s in 0..steps {
        let t = s as f64 * 1e-3;
        let mut nodal = vec![0.0; 6 * n];
        for (i, p) in model.mesh().nodes().iter().enumerate() {
            nodal[6 * i + 2] = 200.0 * p[0] * (1.0 + 0.3 * p[1]) * (30.0 * t).sin();
        }
        iterations += d.step(&LoadCase::nodal(nodal)).unwrap().iterations;
    }
    let ms = t0.elapsed().as_secs_f64() * 1e3 / steps as f64;
    println!(
        "{steps} steps: {ms:.3} ms per step, {:.2} iterations and {:.2} factorisations per step",
        iterations as f64 / steps as f64,
        d.factorisations() as f64 / steps as f64
    );
}
