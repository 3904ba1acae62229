//! Nonlinear dynamics of a clamped strip (benchmarks.md D: L = 10, b = 1, h = 0.1, E = 1.2e6, ν = 0,
//! ρ = 3.1314e-4 → first bending frequency 10.0 Hz), the paper's §5.1 comparisons of the
//! energy-conserving scheme (paper eqs. 4–14) with nonlinear Newmark, and second-order convergence in Δt.
//! Reference numbers and tolerances: tests/data/README.md, "Nonlinear statics and dynamics".

use std::sync::Arc;

use coro_core::assembly::clamp_nodes;
use coro_core::corotation::CorotationalModel;
use coro_core::dynamics::{Dynamics, DynamicsOptions, Scheme};
use coro_core::loads::LoadCase;
use coro_core::solver::newton::{solve_static, NonlinearSystem, StaticOptions};
use coro_core::{Mesh, ShellSection};

const PERIOD: f64 = 0.1; // 1 / 10.0 Hz

fn strip(nx: usize) -> (Arc<CorotationalModel>, Vec<bool>, [usize; 2]) {
    let mesh = Mesh::rectangle(10.0, 1.0, nx, 1).unwrap();
    let section = ShellSection::new(1.2e6, 0.0, 3.1314e-4, 0.1).unwrap();
    let model = Arc::new(CorotationalModel::new(mesh, section, 1e-3).unwrap());
    let fixed = clamp_nodes(model.n_nodes(), &[0, nx + 1]);
    (model, fixed, [nx, 2 * nx + 1])
}

fn tip_load(model: &CorotationalModel, tips: [usize; 2], p: f64) -> LoadCase {
    let mut f = vec![0.0; model.n_dofs()];
    for t in tips {
        f[6 * t + 2] = 0.5 * p;
    }
    LoadCase::nodal(f)
}

struct Run {
    energy: Vec<f64>,
    tip_w: Vec<f64>,
    error: Option<String>,
}

impl Run {
    fn drift(&self) -> f64 {
        let e0 = self.energy[0];
        self.energy
            .iter()
            .map(|e| (e - e0).abs())
            .fold(0.0, f64::max)
            / e0
    }
}

/// Release the strip from its static deflection under a total tip force `p` and integrate.
fn release(scheme: Scheme, p: f64, dt: f64, steps: usize) -> Run {
    release_with(scheme, p, steps, DynamicsOptions::new(dt)).0
}

/// [`release`] with explicit options; also returns the number of tangent factorisations.
fn release_with(scheme: Scheme, p: f64, steps: usize, options: DynamicsOptions) -> (Run, usize) {
    let (model, fixed, tips) = strip(10);
    let mut sys = NonlinearSystem::new(model.clone(), &fixed).unwrap();
    let st = solve_static(
        &mut sys,
        &tip_load(&model, tips, p),
        &StaticOptions::default(),
        None,
    )
    .unwrap();
    let state0 = st.last().unwrap().state.clone();
    let mut dy = Dynamics::new(sys, scheme, options).unwrap();
    dy.set_nodal_state(state0, &vec![0.0; model.n_dofs()])
        .unwrap();
    let free = LoadCase::default();
    let mut run = Run {
        energy: vec![dy.energies().balance()],
        tip_w: vec![dy.state().translations[tips[0]].z],
        error: None,
    };
    for _ in 0..steps {
        if let Err(e) = dy.step(&free) {
            run.error = Some(e.to_string());
            break;
        }
        run.energy.push(dy.energies().balance());
        run.tip_w.push(dy.state().translations[tips[0]].z);
    }
    let factorisations = dy.factorisations();
    (run, factorisations)
}

#[test]
fn linear_strip_vibrates_at_ten_hertz() {
    let (model, fixed, tips) = strip(10);
    let mut sys = NonlinearSystem::new(model.clone(), &fixed).unwrap();
    let st = solve_static(
        &mut sys,
        &tip_load(&model, tips, 1e-4),
        &StaticOptions {
            steps: 1,
            ..Default::default()
        },
        None,
    )
    .unwrap();
    let dt = 2e-4;
    let mut dy = Dynamics::new(sys, Scheme::LinearNewmark, DynamicsOptions::new(dt)).unwrap();
    dy.set_state(&st[0].state.to_dofs(), &vec![0.0; model.n_dofs()])
        .unwrap();
    let e0 = dy.energies().balance();
    let mut crossings = Vec::new();
    let mut prev = dy.displacement()[6 * tips[0] + 2];
    for k in 1..=10_000 {
        dy.step(&LoadCase::default()).unwrap();
        let w = dy.displacement()[6 * tips[0] + 2];
        if prev > 0.0 && w <= 0.0 {
            crossings.push((k as f64 - 1.0 + prev / (prev - w)) * dt);
        }
        prev = w;
    }
    let periods = crossings.len() - 1;
    let f = periods as f64 / (crossings[periods] - crossings[0]);
    eprintln!("first bending frequency {f:.4} Hz over {periods} periods");
    assert!((f - 10.0).abs() < 0.1, "f1 = {f} Hz");
    // Linear trapezoidal rule, undamped: energy conserved to round-off.
    let drift = (dy.energies().balance() - e0).abs() / e0;
    eprintln!("linear Newmark energy drift over 10^4 steps: {drift:.2e}");
    assert!(drift < 1e-9);
}

#[test]
fn energy_conserving_scheme_keeps_total_energy_in_large_amplitude_free_vibration() {
    // Released from w_tip = 6.03 (60 % of L), Δt = T/100, 5000 steps = 50 periods.
    let ec = release(Scheme::EnergyConserving, 3.0, 1e-3, 5000);
    assert!(ec.error.is_none(), "{:?}", ec.error);
    let amp = ec.tip_w.iter().cloned().fold(f64::INFINITY, f64::min);
    eprintln!(
        "energy-conserving: 5000 steps, max |E − E0|/E0 = {:.3e}, w0 = {:.3}, min w = {amp:.3}",
        ec.drift(),
        ec.tip_w[0]
    );
    assert!(ec.drift() < 1e-3, "energy drift {:e}", ec.drift());
    assert!(
        amp < -5.5,
        "the strip swings through to the other side: {amp}"
    );
}

/// Modified Newton (a stale tangent with Anderson-accelerated iterations, then one refactorisation kept
/// while the residual falls tenfold per iteration) converges to the same
/// steps as full Newton, with fewer factorisations: on the large-amplitude swing (tip from +60 % to
/// −60 % of L, the tangent changing most) and on a moderate one (≈ 6 % of L, geometric stiffening
/// still first order).
#[test]
fn modified_newton_follows_full_newton_with_fewer_factorisations() {
    let steps = 300;
    for (p, saving) in [(3.0, 1.0), (0.3, 0.5)] {
        let full = release_with(
            Scheme::EnergyConserving,
            p,
            steps,
            DynamicsOptions::new(1e-3),
        );
        let modified = release_with(
            Scheme::EnergyConserving,
            p,
            steps,
            DynamicsOptions {
                modified_newton: true,
                ..DynamicsOptions::new(1e-3)
            },
        );
        assert!(full.0.error.is_none() && modified.0.error.is_none());
        let dw = full
            .0
            .tip_w
            .iter()
            .zip(&modified.0.tip_w)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "P = {p}: w0 = {:.3}, modified vs full Newton over {steps} steps: max |Δw_tip| = {dw:.2e} \
             (L = 10); factorisations {} vs {}",
            full.0.tip_w[0], modified.1, full.1
        );
        assert!(
            dw < 1e-6 * full.0.tip_w[0].abs(),
            "tip histories differ by {dw}"
        );
        assert!((modified.0.drift() - full.0.drift()).abs() < 1e-6);
        assert!(
            (modified.1 as f64) < saving * full.1 as f64,
            "{} vs {}",
            modified.1,
            full.1
        );
    }
}

/// A step whose corrector cannot converge within its iteration budget at Δt is retried in halves
/// (max_step_halvings) and then goes on at Δt; without retries the same run stops with the typed error.
#[test]
fn failed_steps_are_retried_in_halves() {
    let opts = DynamicsOptions {
        max_iterations: 3,
        ..DynamicsOptions::new(4e-3)
    };
    let (plain, _) = release_with(Scheme::EnergyConserving, 3.0, 100, opts);
    let err = plain
        .error
        .expect("Δt = 4e-3 with 3 iterations fails on the 60 % L swing");
    assert!(
        err.contains("not converged") || err.contains("diverged"),
        "{err}"
    );
    let failed_at = plain.energy.len() - 1;
    let (model, fixed, tips) = strip(10);
    let mut sys = NonlinearSystem::new(model.clone(), &fixed).unwrap();
    let st = solve_static(
        &mut sys,
        &tip_load(&model, tips, 3.0),
        &StaticOptions::default(),
        None,
    )
    .unwrap();
    let mut dy = Dynamics::new(
        sys,
        Scheme::EnergyConserving,
        DynamicsOptions {
            max_step_halvings: 4,
            ..opts
        },
    )
    .unwrap();
    dy.set_nodal_state(st.last().unwrap().state.clone(), &vec![0.0; model.n_dofs()])
        .unwrap();
    let e0 = dy.energies().balance();
    for _ in 0..100 {
        dy.step(&LoadCase::default()).unwrap();
    }
    let drift = (dy.energies().balance() - e0).abs() / e0;
    eprintln!(
        "plain run failed at step {failed_at}; with halvings: 100 steps, {} halved, drift {drift:.2e}",
        dy.step_halvings()
    );
    assert!(dy.step_halvings() > 0);
    assert!((dy.time() - 0.4).abs() < 1e-12);
    assert!(drift < 1e-2, "energy drift {drift}");
}

#[test]
fn newmark_loses_energy_conservation_on_the_same_problem() {
    let ec = release(Scheme::EnergyConserving, 3.0, 1e-3, 2000);
    let nm = release(Scheme::Newmark, 3.0, 1e-3, 2000);
    eprintln!(
        "Newmark: {} steps, max |E − E0|/E0 = {:.3e} ({}); energy-conserving: {:.3e}",
        nm.energy.len() - 1,
        nm.drift(),
        nm.error.as_deref().unwrap_or("no failure"),
        ec.drift()
    );
    // The paper's observation (§5.1.2, fig. 10): Newmark's energy is not preserved, and it fails.
    assert!(nm.error.is_some() || nm.drift() > 10.0 * ec.drift());
}

/// Tip w at t = T under the smooth tip load F(t) = F0 (1 − cos(π t / T))/2 from rest.
fn smooth_run(scheme: Scheme, n: usize) -> f64 {
    let (model, fixed, tips) = strip(10);
    let sys = NonlinearSystem::new(model.clone(), &fixed).unwrap();
    let dt = PERIOD / n as f64;
    let mut dy = Dynamics::new(
        sys,
        scheme,
        DynamicsOptions {
            tolerance: 1e-11,
            ..DynamicsOptions::new(dt)
        },
    )
    .unwrap();
    let f0 = 1.0;
    for k in 0..n {
        // mid-step load for the energy-conserving scheme (paper eq. 5), end-of-step load for Newmark
        let t = match scheme {
            Scheme::EnergyConserving => (k as f64 + 0.5) * dt,
            _ => (k as f64 + 1.0) * dt,
        };
        let f = f0 * 0.5 * (1.0 - (std::f64::consts::PI * t / PERIOD).cos());
        dy.step(&tip_load(&model, tips, f)).unwrap();
    }
    dy.state().translations[tips[0]].z
}

#[test]
fn both_schemes_converge_at_second_order_in_the_time_step() {
    for scheme in [Scheme::EnergyConserving, Scheme::Newmark] {
        let reference = smooth_run(scheme, 2560);
        let errs: Vec<f64> = [40, 80, 160, 320]
            .iter()
            .map(|&n| (smooth_run(scheme, n) - reference).abs())
            .collect();
        let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        eprintln!(
            "{scheme:?}: w(T) = {reference:.6}, errors {errs:.3?}, observed orders {orders:.3?}"
        );
        for p in &orders {
            assert!((p - 2.0).abs() < 0.25, "{scheme:?}: order {p}");
        }
    }
}
