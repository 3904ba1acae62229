//! Newmark's trapezoidal rule (average acceleration, β = ¼, γ = ½; Newmark 1959), nonlinear
//! (corotational force and tangent) and linear.
//!
//! With `Δp = p_t+Δt − p_t`: `p̈_t+Δt = 4(Δp − Δt ṗ_t)/Δt² − p̈_t`, `ṗ_t+Δt = 2Δp/Δt − ṗ_t`, and the
//! equation of motion is enforced at `t + Δt` (paper eq. 4 with damping):
//! `g = f_int(p_t+Δt) + C ṗ_t+Δt + M p̈_t+Δt − f_ext,t+Δt = 0`.
//!
//! - nonlinear: Newton on `Δp` (rotations as the rotation-vector increment of the nodal triad, see
//!   `dynamics`), tangent `K_T − ∂f_ext/∂p + 4M/Δt² + 2C/Δt` (rotational columns times `T_s(Δθ)`),
//!   sparse LU; predictor `Δp = Δt ṗ_t`, with the same restarts as the energy-conserving scheme;
//! - linear: `(K₀ + 4M/Δt² + 2C/Δt) Δp = f_ext,t+Δt − K₀ p_t + M(4ṗ_t/Δt + p̈_t) + C ṗ_t`, one Cholesky
//!   factorisation for the whole run; loads are taken on the initial geometry.
//!
//! The initial acceleration solves `M p̈₀ = f_ext − f_int(p₀) − C ṗ₀` with the load of the first step
//! (a load applied at t = 0 or released at t = 0⁺ both start this way). External work is the
//! trapezoidal `Δpᵀ (f_ext,t + f_ext,t+Δt)/2`.

use super::{
    dot, newton_corrector, norm, to_increment_coordinates, Dynamics, Evaluation, History, StepInfo,
    Stop,
};
use crate::corotation::NodalState;
use crate::error::{CoroError, Result};
use crate::loads::LoadCase;
use crate::solver::linear::SparseCholesky;

/// `M⁻¹ r` (one Cholesky of the free mass; called once per run).
fn solve_mass(d: &Dynamics, r: &[f64]) -> Result<Vec<f64>> {
    let mut ch = SparseCholesky::analyse(d.mass.symbolic(), "mass")?;
    ch.factorise(d.mass.as_ref())?;
    ch.solve(r)
}

/// What the corrector keeps of a Newmark iterate: end state, velocity and acceleration, the load at
/// t + Δt and the strain energy.
struct Iterate {
    state: NodalState,
    v_new: Vec<f64>,
    a_new: Vec<f64>,
    fe_new: Vec<f64>,
    u_new: f64,
}

/// One step of the nonlinear trapezoidal rule with the load `loads` at t + Δt (the corrector:
/// [`super::newton_corrector`]).
pub(super) fn step_nonlinear(d: &mut Dynamics, loads: &LoadCase) -> Result<StepInfo> {
    let dt = d.options.dt;
    let (a_r, b_r) = d.options.rayleigh;
    let model = d.system.shared_model();
    let History::Newmark {
        acceleration,
        load_prev,
    } = &d.history
    else {
        return Err(CoroError::Invalid {
            name: "scheme",
            reason: "history does not match the scheme".into(),
        });
    };
    let (acceleration, load_prev) = (acceleration.clone(), load_prev.clone());
    let state_t = d.state.clone();
    let config_dep = loads.is_configuration_dependent();
    let fe_first = d
        .system
        .assembler()
        .to_free(&loads.force(&model, &state_t)?);
    let (acc_t, fe_t) = match (acceleration, load_prev) {
        (Some(a), Some(f)) => (a, f),
        _ => {
            let (fi, _) = d.system.internal_force_free(&state_t)?;
            let cv = d.damping_times(&d.velocity);
            let r: Vec<f64> = (0..fi.len()).map(|i| fe_first[i] - fi[i] - cv[i]).collect();
            (solve_mass(d, &r)?, fe_first.clone())
        }
    };
    // Predictors, tried in turn until Newton converges (the energy-conserving scheme gets the same
    // retries): constant velocity Δp = Δt ṗ_t first — the "unchanged acceleration" predictor
    // Δt ṗ_t + Δt² p̈_t/4 carries the stiff membrane/drilling content of p̈_t into every step and made
    // Newton fail within ten steps on the large-amplitude strip — then Δp = 0, then that one.
    let starts = [
        d.velocity.iter().map(|v| dt * v).collect::<Vec<f64>>(),
        vec![0.0; d.velocity.len()],
        d.velocity
            .iter()
            .zip(&acc_t)
            .map(|(v, a)| dt * v + 0.25 * dt * dt * a)
            .collect(),
    ];
    let cm = 4.0 / (dt * dt) + 2.0 * a_r / dt;
    let ck = 2.0 * b_r / dt;
    let owners = d.system.owners().to_vec();
    let evaluate =
        |d: &mut Dynamics, dp: &[f64]| -> std::result::Result<Evaluation<Iterate>, Stop> {
            let state = d.advance(&state_t, dp);
            let v_new: Vec<f64> = dp
                .iter()
                .zip(&d.velocity)
                .map(|(x, v)| 2.0 * x / dt - v)
                .collect();
            d.check_divergence(&state, &v_new).map_err(Stop::Retry)?;
            let a_new: Vec<f64> = (0..dp.len())
                .map(|i| 4.0 * (dp[i] - dt * d.velocity[i]) / (dt * dt) - acc_t[i])
                .collect();
            let (fi, u_new) = d.system.internal_force_free(&state).map_err(Stop::Retry)?;
            let fe_new = if config_dep {
                let force = loads.force(&model, &state).map_err(Stop::Abort)?;
                d.system.assembler().to_free(&force)
            } else {
                fe_first.clone()
            };
            let inertia = d.mass_product.apply(&a_new);
            let damping = d.damping_times(&v_new);
            let g: Vec<f64> = (0..dp.len())
                .map(|i| fi[i] + damping[i] + inertia[i] - fe_new[i])
                .collect();
            let reference = norm(&fi).max(norm(&fe_new)).max(norm(&inertia)).max(1e-300);
            let floor = model.residual_floor(&state);
            Ok(Evaluation {
                residual: g,
                reference,
                floor,
                keep: Iterate {
                    state,
                    v_new,
                    a_new,
                    fe_new,
                    u_new,
                },
            })
        };
    let factorise = |d: &mut Dynamics, dp: &[f64], it: &Iterate| -> Result<()> {
        let m = model.clone();
        let st = &it.state;
        let ow = &owners;
        let ts = d.increment_tangents(dp);
        let ts = &ts;
        let block = move |e: usize| -> Result<crate::corotation::Mat24> {
            let mut k = m.element_tangent(e, st)?;
            if config_dep {
                if let Some(kl) = loads.element_load_stiffness(&m, st, e, ow) {
                    k -= kl;
                }
            }
            to_increment_coordinates(&mut k, &m.mesh().elements()[e], ts);
            Ok(k)
        };
        if ck != 0.0 {
            d.system
                .factorise_with(block, &[(cm, &d.mass), (ck, &d.k0)])
        } else {
            d.system.factorise_with(block, &[(cm, &d.mass)])
        }
    };
    let (dp, it, info) = newton_corrector(d, Vec::from(starts), false, evaluate, factorise)?;
    let Iterate {
        state,
        v_new,
        a_new,
        fe_new,
        u_new,
    } = it;
    finish(d, &dp, &fe_t, &fe_new, &v_new);
    d.energies.strain = u_new;
    d.state = state;
    d.velocity = v_new;
    d.history = History::Newmark {
        acceleration: Some(a_new),
        load_prev: Some(fe_new),
    };
    Ok(info)
}

/// Work, damping and kinetic energy of a converged step.
fn finish(d: &mut Dynamics, dp: &[f64], fe_t: &[f64], fe_new: &[f64], v_new: &[f64]) {
    let dt = d.options.dt;
    let favg: Vec<f64> = fe_t
        .iter()
        .zip(fe_new)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    d.energies.external_work += dot(dp, &favg);
    let cdp = d.damping_times(dp);
    d.energies.damping_work += dot(dp, &cdp) / dt;
    d.energies.kinetic = 0.5 * dot(v_new, &d.mass_product.apply(v_new));
}

/// One step of the linear trapezoidal rule with the load `loads` at t + Δt (initial geometry).
pub(super) fn step_linear(d: &mut Dynamics, loads: &LoadCase) -> Result<StepInfo> {
    let dt = d.options.dt;
    let model = d.system.shared_model();
    let reference_state = NodalState::undeformed(model.n_nodes());
    let fe_new = d
        .system
        .assembler()
        .to_free(&loads.force(&model, &reference_state)?);
    let History::Linear {
        p,
        acceleration,
        load_prev,
        ..
    } = &d.history
    else {
        return Err(CoroError::Invalid {
            name: "scheme",
            reason: "history does not match the scheme".into(),
        });
    };
    let p = p.clone();
    let (acc_t, fe_t) = match (acceleration.clone(), load_prev.clone()) {
        (Some(a), Some(f)) => (a, f),
        _ => {
            let kp = d.k0_product.apply(&p);
            let cv = d.damping_times(&d.velocity);
            let r: Vec<f64> = (0..p.len()).map(|i| fe_new[i] - kp[i] - cv[i]).collect();
            (solve_mass(d, &r)?, fe_new.clone())
        }
    };
    let kp = d.k0_product.apply(&p);
    let mterm: Vec<f64> = (0..p.len())
        .map(|i| 4.0 * d.velocity[i] / dt + acc_t[i])
        .collect();
    let mv = d.mass_product.apply(&mterm);
    let cv = d.damping_times(&d.velocity);
    let mut dp: Vec<f64> = (0..p.len())
        .map(|i| fe_new[i] - kp[i] + mv[i] + cv[i])
        .collect();
    let History::Linear { cholesky, .. } = &d.history else {
        return Err(CoroError::Invalid {
            name: "scheme",
            reason: "history does not match the scheme".into(),
        });
    };
    cholesky.solve_in_place(&mut dp)?;
    let v_new: Vec<f64> = dp
        .iter()
        .zip(&d.velocity)
        .map(|(x, v)| 2.0 * x / dt - v)
        .collect();
    let a_new: Vec<f64> = (0..dp.len())
        .map(|i| 4.0 * (dp[i] - dt * d.velocity[i]) / (dt * dt) - acc_t[i])
        .collect();
    let p_new: Vec<f64> = p.iter().zip(&dp).map(|(a, b)| a + b).collect();
    let full = d.system.assembler().to_full(&p_new);
    let state = NodalState::from_dofs(&full).map_err(|_| CoroError::Diverged {
        step: d.steps + 1,
        reason: "non-finite displacement".into(),
    })?;
    d.check_divergence(&state, &v_new)?;
    finish(d, &dp, &fe_t, &fe_new, &v_new);
    d.energies.strain = 0.5 * dot(&p_new, &d.k0_product.apply(&p_new));
    d.state = state;
    d.velocity = v_new;
    if let History::Linear {
        p,
        acceleration,
        load_prev,
        ..
    } = &mut d.history
    {
        *p = p_new;
        *acceleration = Some(a_new);
        *load_prev = Some(fe_new);
    }
    Ok(StepInfo {
        iterations: 1,
        residual_norm: 0.0,
    })
}
