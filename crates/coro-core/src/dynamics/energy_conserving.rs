//! The approximately-energy-conserving corotational algorithm (Crisfield & Shi 1994; Crisfield et al.
//! 1997), exactly as paper eqs. 4–14.
//!
//! Mid-step equation (paper eq. 5, with Rayleigh damping added at the mid-point):
//! `ḡ_m+ = ((T_t + T_t+Δt)/2)ᵀ f_iL,m+ − f_e,m+ + M (ṗ_t+Δt − ṗ_t)/Δt + C (ṗ_t + ṗ_t+Δt)/2 = 0`,
//! `f_iL,m+ = (f_iL,t + f_iL,t+Δt)/2` element by element — the average of the end forces, not the force
//! at the mid-step displacement.
//!
//! - **Predictor** (eqs. 6–10): `K̄_T,m− Δp = f_e,m+ − f_i,m− + (2/Δt) M ṗ_t` with `K̄_T,m−` and
//!   `f_i,m−` kept from the previous step (the LU of the last corrector matrix is reused as is);
//!   `p_t+Δt = p_t + Δp` (eq. 9), `ṗ_t+Δt = 2Δp/Δt − ṗ_t` (eq. 10).
//! - **Corrector** (eqs. 11–14): `ḡ^(i−1) + K̄_T,m+^(i−1) δp = 0` with the non-symmetric tangent of
//!   eq. 13, `K̄_T,m+ = ½ ((T_t + T_t+Δt)/2)ᵀ K_L T_t+Δt + K_tσ + 2M/Δt² + C/Δt`, where, following eq.
//!   12, `K_tσ = ½ ∂(T_t+Δtᵀ f̂)/∂p` is the corotational geometric stiffness at `t + Δt` evaluated with
//!   the mid-step local force `f̂ = f_iL,m+` (`ElementKinematics::geometric_stiffness`). The inertia
//!   and damping terms follow from eq. 14 (`δṗ = 2 δp/Δt`), as in eq. 7. The system is solved by the
//!   sparse LU whose symbolic analysis was done once.
//! - The unknowns are the paper's additive increments (rotation-vector increments `Δθ` of the nodal
//!   triads); the element tangents, in spins, get their rotational columns multiplied by
//!   `T_s(Δθ)` (`Dynamics::increment_tangents`) so the corrector's Newton is exact.
//! - Should Newton fail from the paper's predictor (it can, on the stiff membrane modes of a thin
//!   strip at large Δt), the corrector restarts from `Δp = Δt ṗ_t`, then from `Δp = 0`, before the step
//!   reports [`CoroError::NotConverged`] or [`CoroError::Diverged`].
//! - On convergence `K̄_T,m− ← K̄_T,m+`, `f_i,m− ← f_i,m+`, and `T_t`, `f_iL,t` of every element move
//!   to the new end of the step.
//!
//! The first step uses `f_i,m− = f_i(p₀)` and `K̄_T,m−` of eq. 13 at `p₀` (`T_t = T_t+Δt = T₀`).
//! Configuration-dependent loads (follower pressure, eq. 17) enter as the average of their values at
//! the two ends, `f_e,m+ = (f_e(p_t) + f_e(p_t+Δt))/2`, with half their load stiffness.

use rayon::prelude::*;

use super::{dot, norm, to_increment_coordinates, Dynamics, Evaluation, History, StepInfo, Stop};
use crate::corotation::{sandwich_add, Mat24, NodalState, Vec24};
use crate::error::{CoroError, Result};
use crate::loads::LoadCase;

/// Per-element results at the end of the step, one slot per element: `T_t+Δt` and `f_iL,t+Δt`.
/// Filled in place by [`evaluate`] (a 24 × 24 `T` per element is 4.6 KB: built once into its slot,
/// never moved, and the two arrays become the next step's `T_t`, `f_iL,t` as they are).
struct Ends {
    t: Vec<Mat24>,
    fl: Vec<Vec24>,
}

/// What the corrector keeps of an iterate: end state and velocity, per-element end data, mid-step
/// internal force, strain energy and mid-step external load.
struct Iterate {
    state: NodalState,
    v_new: Vec<f64>,
    ends: Ends,
    fi_mid: Vec<f64>,
    u_new: f64,
    fe_m: Vec<f64>,
}

/// A converged step: its report and the corrector's last iterate (see [`Iterate`]).
struct Converged {
    info: StepInfo,
    it: Iterate,
}

/// One element's output slots in [`evaluate`]: `T_t+Δt`, `f_iL,t+Δt`, mid-step force, strain energy.
type ElementSlots<'a> = (((&'a mut Mat24, &'a mut Vec24), &'a mut Vec24), &'a mut f64);

/// The element part of the residual at the end-of-step `state`: per element `T_t+Δt`, `f_iL,t+Δt`
/// and the mid-step global force `((T_t + T_t+Δt)/2)ᵀ (f_iL,t + f_iL,t+Δt)/2` (paper eq. 5), summed
/// into the free-DOF `f_i,m+`; and the strain energy. The element loop runs in parallel from 64
/// elements on, each element writing its own slots.
fn evaluate(
    d: &Dynamics,
    state: &NodalState,
    t_prev: &[Mat24],
    fl_prev: &[Vec24],
) -> Result<(Ends, Vec<f64>, f64)> {
    let model = d.system.model();
    let n_el = model.mesh().n_elements();
    let mut ends = Ends {
        t: vec![Mat24::zeros(); n_el],
        fl: vec![Vec24::zeros(); n_el],
    };
    let mut f_mid = vec![Vec24::zeros(); n_el];
    let mut energy = vec![0.0; n_el];
    // `true` where the element's frame came out finite
    let per = |(e, (((t, fl), fm), u)): (usize, ElementSlots<'_>)| {
        let kin = model.element_kinematics(e, state);
        if !kin.is_finite() {
            return false;
        }
        *fl = model.element_local_stiffness(e) * kin.p_local;
        let fbar = (fl_prev[e] + *fl) * 0.5;
        // T̄ᵀ f̄ with T̄ = (T_t + T_t+Δt)/2, without forming T̄
        *fm = (t_prev[e].tr_mul(&fbar) + kin.t.tr_mul(&fbar)) * 0.5;
        *u = 0.5 * kin.p_local.dot(fl);
        t.copy_from(&kin.t);
        true
    };
    // Each element's slots, zipped: parallel (`par_iter_mut`) from 64 elements on, else in turn.
    macro_rules! slots {
        ($iter:ident) => {
            ends.t
                .$iter()
                .zip(ends.fl.$iter())
                .zip(f_mid.$iter())
                .zip(energy.$iter())
                .enumerate()
        };
    }
    let finite: Vec<bool> = if n_el >= 64 {
        slots!(par_iter_mut).with_min_len(16).map(per).collect()
    } else {
        slots!(iter_mut).map(per).collect()
    };
    if let Some(e) = finite.iter().position(|ok| !ok) {
        return Err(CoroError::Diverged {
            step: d.steps + 1,
            reason: format!("element {e} collapsed (non-finite frame)"),
        });
    }
    let mut full = vec![0.0; model.n_dofs()];
    for (e, fm) in f_mid.iter().enumerate() {
        model.scatter(e, fm, &mut full);
    }
    let u = energy.iter().sum();
    Ok((ends, d.system.assembler().to_free(&full), u))
}

/// Assemble and factorise `K̄_T,m+` (paper eq. 13 plus inertia, damping and half the load stiffness)
/// at the end-of-step state `state`.
fn factorise_corrector(
    d: &mut Dynamics,
    state: &NodalState,
    t_prev: &[Mat24],
    fl_prev: &[Vec24],
    loads: &LoadCase,
    dp: &[f64],
) -> Result<()> {
    let dt = d.options.dt;
    let ts = d.increment_tangents(dp);
    let (a, b) = d.options.rayleigh;
    let model = d.system.shared_model();
    let owners = d.system.owners().to_vec();
    let config_dep = loads.is_configuration_dependent();
    let block = |e: usize| -> Result<Mat24> {
        let kin = model.element_kinematics(e, state);
        if !kin.is_finite() {
            return Err(CoroError::Diverged {
                step: 0,
                reason: format!("element {e} collapsed (non-finite frame)"),
            });
        }
        let kl = model.element_local_stiffness(e);
        let fl = kl * kin.p_local;
        let fbar = (fl_prev[e] + fl) * 0.5;
        let tbar = (t_prev[e] + kin.t) * 0.5;
        let mut k = kin.geometric_stiffness(&fbar);
        sandwich_add(&tbar, kl, &kin.t, &mut k);
        k *= 0.5;
        if config_dep {
            if let Some(kload) = loads.element_load_stiffness(&model, state, e, &owners) {
                k -= kload * 0.5;
            }
        }
        to_increment_coordinates(&mut k, &model.mesh().elements()[e], &ts);
        Ok(k)
    };
    let cm = 2.0 / (dt * dt) + a / dt;
    let ck = b / dt;
    if ck != 0.0 {
        d.system
            .factorise_with(block, &[(cm, &d.mass), (ck, &d.k0)])
    } else {
        d.system.factorise_with(block, &[(cm, &d.mass)])
    }
}

/// One step of the energy-conserving scheme with mid-step load `loads` (`f_e,m+`).
pub(super) fn step(d: &mut Dynamics, loads: &LoadCase) -> Result<StepInfo> {
    let dt = d.options.dt;
    let model = d.system.shared_model();
    let History::EnergyConserving {
        t_prev,
        fl_prev,
        fi_mid_prev,
        tangent_ready,
    } = std::mem::replace(
        &mut d.history,
        History::EnergyConserving {
            t_prev: Vec::new(),
            fl_prev: Vec::new(),
            fi_mid_prev: Vec::new(),
            tangent_ready: false,
        },
    )
    else {
        return Err(CoroError::Invalid {
            name: "scheme",
            reason: "history does not match the scheme".into(),
        });
    };
    let result = (|| -> Result<Converged> {
        let state_t = d.state.clone();
        let config_dep = loads.is_configuration_dependent();
        let fe_t = d
            .system
            .assembler()
            .to_free(&loads.force(&model, &state_t)?);
        // Predictor (paper eqs. 6–10).
        if !tangent_ready {
            let zero = vec![0.0; d.velocity.len()];
            factorise_corrector(d, &state_t, &t_prev, &fl_prev, loads, &zero)?;
        }
        let mv = d.mass_product.apply(&d.velocity);
        let mut paper: Vec<f64> = fe_t
            .iter()
            .zip(fi_mid_prev.iter())
            .zip(&mv)
            .map(|((f, fi), m)| f - fi + 2.0 / dt * m)
            .collect();
        d.system.solve_in_place(&mut paper)?;
        // Corrector (paper eqs. 11–14) from the paper's predictor; should Newton fail from it (a poor
        // predictor on stiff membrane modes), retry from Δp = Δt ṗ_t, then from Δp = 0.
        let starts = [
            paper,
            d.velocity.iter().map(|v| dt * v).collect(),
            vec![0.0; d.velocity.len()],
        ];
        let residual =
            |d: &mut Dynamics, dp: &[f64]| -> std::result::Result<Evaluation<Iterate>, Stop> {
                let state = d.advance(&state_t, dp);
                let v_new: Vec<f64> = dp
                    .iter()
                    .zip(&d.velocity)
                    .map(|(x, v)| 2.0 * x / dt - v)
                    .collect();
                d.check_divergence(&state, &v_new).map_err(Stop::Retry)?;
                let (ends, fi_mid, u_new) =
                    evaluate(d, &state, &t_prev, &fl_prev).map_err(Stop::Retry)?;
                let fe_m: Vec<f64> = if config_dep {
                    let force = loads.force(&model, &state).map_err(Stop::Abort)?;
                    let fe_new = d.system.assembler().to_free(&force);
                    fe_t.iter()
                        .zip(&fe_new)
                        .map(|(a, b)| 0.5 * (a + b))
                        .collect()
                } else {
                    fe_t.clone()
                };
                let dv: Vec<f64> = v_new
                    .iter()
                    .zip(&d.velocity)
                    .map(|(a, b)| (a - b) / dt)
                    .collect();
                let inertia = d.mass_product.apply(&dv);
                let vsum: Vec<f64> = v_new
                    .iter()
                    .zip(&d.velocity)
                    .map(|(a, b)| 0.5 * (a + b))
                    .collect();
                let damping = d.damping_times(&vsum);
                let g: Vec<f64> = (0..dp.len())
                    .map(|i| fi_mid[i] - fe_m[i] + inertia[i] + damping[i])
                    .collect();
                let reference = norm(&fi_mid)
                    .max(norm(&fe_m))
                    .max(norm(&inertia))
                    .max(1e-300);
                let floor = model.residual_floor(&state);
                Ok(Evaluation {
                    residual: g,
                    reference,
                    floor,
                    keep: Iterate {
                        state,
                        v_new,
                        ends,
                        fi_mid,
                        u_new,
                        fe_m,
                    },
                })
            };
        let factorise = |d: &mut Dynamics, dp: &[f64], it: &Iterate| -> Result<()> {
            factorise_corrector(d, &it.state, &t_prev, &fl_prev, loads, dp)
        };
        let modified = d.options.modified_newton;
        let (_, it, info) =
            super::newton_corrector(d, Vec::from(starts), modified, residual, factorise)?;
        Ok(Converged { info, it })
    })();
    match result {
        Ok(Converged { info, it }) => {
            // Energies of the step: ΔW = Δpᵀ f_e,m+, ΔD = Δpᵀ C Δp / Δt.
            let dp: Vec<f64> = {
                let mut s = vec![0.0; it.v_new.len()];
                for i in 0..s.len() {
                    s[i] = 0.5 * dt * (it.v_new[i] + d.velocity[i]);
                }
                s
            };
            d.energies.external_work += dot(&dp, &it.fe_m);
            let cdp = d.damping_times(&dp);
            d.energies.damping_work += dot(&dp, &cdp) / dt;
            d.energies.kinetic = 0.5 * dot(&it.v_new, &d.mass_product.apply(&it.v_new));
            d.energies.strain = it.u_new;
            d.state = it.state;
            d.velocity = it.v_new;
            d.history = History::EnergyConserving {
                t_prev: it.ends.t,
                fl_prev: it.ends.fl,
                fi_mid_prev: it.fi_mid,
                // The LU now holds the last corrector matrix K̄_T,m+ (or, if the predictor already
                // converged, the previous K̄_T,m−): the next predictor's K̄_T,m−.
                tangent_ready: true,
            };
            Ok(info)
        }
        Err(e) => {
            d.history = History::EnergyConserving {
                t_prev,
                fl_prev,
                fi_mid_prev,
                tangent_ready: false,
            };
            Err(e)
        }
    }
}
