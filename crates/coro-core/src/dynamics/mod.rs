//! Time integrators: approximately-energy-conserving (paper eqs. 4-14) and Newmark.
//!
//! [`Dynamics`] advances `M p̈ + C ṗ + f_int(p) = f_ext` one step at a time (the aeroelastic loop gives
//! new loads every step). Three schemes ([`Scheme`]):
//!
//! - [`Scheme::EnergyConserving`] — Crisfield & Shi's approximately-energy-conserving mid-point
//!   algorithm exactly as paper eqs. 4–14 ([`energy_conserving`]): the internal force at the mid-step
//!   is `((T_t + T_t+Δt)/2)ᵀ (f_L,t + f_L,t+Δt)/2`, not the force at the mid-step displacement.
//! - [`Scheme::Newmark`] — nonlinear implicit Newmark, trapezoidal rule (β = ¼, γ = ½), with the
//!   corotational force and tangent ([`newmark`]).
//! - [`Scheme::LinearNewmark`] — the same rule on the linear model `K₀ p` (one Cholesky factorisation).
//!
//! Shared conventions. Unknowns are the free DOFs; rotations follow the paper's additive increment
//! `p_t+Δt = p_t + Δp` (eq. 9) as a rotation-vector increment of the nodal triad,
//! `R_t+Δt = exp([Δθ]×) R_t`, and velocities `ṗ = 2Δp/Δt − ṗ_t` (eq. 10; the trapezoidal rule gives the
//! same relation), so rotational velocities are angular velocities. The mass matrix `M` is the
//! constant one of the initial geometry (translational and rotary inertia, paper eq. 4); Rayleigh
//! damping `C = a M + b K₀` with `K₀` the initial linear stiffness. Energies recorded every step:
//! kinetic `½ ṗᵀ M ṗ`, strain `Σ ½ p_Lᵀ K_L p_L` (linear: `½ pᵀ K₀ p`), external work
//! `Σ Δpᵀ f_ext` (mid-step load for the energy-conserving scheme, trapezoidal average for Newmark) and
//! damping work `Σ Δpᵀ C Δp / Δt`; the balance `K + U + D − W` is constant up to the scheme's error.
//! A non-finite state or a translation beyond `divergence_limit` stops with [`CoroError::Diverged`]
//! before NaNs propagate.

pub mod energy_conserving;
pub mod newmark;

use faer::sparse::SparseColMat;

use crate::corotation::{Mat24, NodalState, Vec24};
use crate::error::{CoroError, Result};
use crate::loads::LoadCase;
use crate::solver::anderson::Anderson;
use crate::solver::linear::SparseCholesky;
use crate::solver::newton::NonlinearSystem;

/// Which time integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    EnergyConserving,
    Newmark,
    LinearNewmark,
}

impl Scheme {
    /// From the case-file / Python name.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "energy-conserving" => Ok(Self::EnergyConserving),
            "newmark" => Ok(Self::Newmark),
            "linear-newmark" => Ok(Self::LinearNewmark),
            other => Err(CoroError::Invalid {
                name: "scheme",
                reason: format!("unknown scheme {other:?} (expected \"energy-conserving\", \"newmark\" or \"linear-newmark\")"),
            }),
        }
    }
}

/// Least residual reduction per corrector iteration before modified Newton refactorises the tangent
/// (once the step has refactorised; see [`ANDERSON_REFRESH_COST`] for the iterations before).
pub const MODIFIED_NEWTON_CONTRACTION: f64 = 0.1;

/// Differences kept by the Anderson acceleration of modified Newton's stale-tangent iterations
/// ([`crate::solver::anderson`]).
pub const ANDERSON_DEPTH: usize = 5;

/// What a factorisation of the tangent costs in residual evaluations (about 5.4 on the demo's plate,
/// 6.4 on the `dynamics_breakdown` one): modified Newton keeps its stale tangent while the last
/// iteration's contraction ρ predicts convergence in at most this many more iterations,
/// `ln(tolerance / ‖g‖) / ln ρ ≤ ANDERSON_REFRESH_COST`.
pub const ANDERSON_REFRESH_COST: f64 = 5.0;

/// Most stale-tangent iterations of a step before modified Newton refactorises the tangent: on the
/// demo's plate a step needs 4–5 on a fresh factorisation and up to 8–9 on one ten steps old, while
/// a factorisation costs about 5.4 residual evaluations.
pub const ANDERSON_MAX_STEPS: usize = 6;

/// Options of a [`Dynamics`] run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsOptions {
    /// Time step Δt (s).
    pub dt: f64,
    /// Rayleigh coefficients (a, b): C = a M + b K₀.
    pub rayleigh: (f64, f64),
    /// HRZ-lumped instead of consistent mass.
    pub lumped_mass: bool,
    /// Relative tolerance of the corrector residual.
    pub tolerance: f64,
    /// Corrector iterations per step.
    pub max_iterations: usize,
    /// Modified Newton in the energy-conserving corrector: keep the factorised tangent of an
    /// earlier step and accelerate its iterations (Anderson, [`crate::solver::anderson`]) while the
    /// last one's contraction predicts convergence sooner than a refactorisation would
    /// ([`ANDERSON_REFRESH_COST`]), for at most [`ANDERSON_MAX_STEPS`] iterations;
    /// then refactorise, and keep that factorisation while each iteration cuts the residual by
    /// [`MODIFIED_NEWTON_CONTRACTION`]. The converged step is the same (same residual tolerance);
    /// only the cost changes. Off: full Newton (paper eq. 13 refactorised every iteration).
    pub modified_newton: bool,
    /// A nonlinear step (energy-conserving or Newmark) whose corrector fails (not converged, or an
    /// iterate past the divergence limit) is retried as two steps of Δt/2 under the same load, down to
    /// Δt / 2^`max_step_halvings`; the original error is returned if that fails too. 0: no retries
    /// (the schemes' own behaviour, as the paper's comparisons need).
    pub max_step_halvings: usize,
    /// A translation larger than this (m) is divergence; `None`: 1000 × the mesh's bounding-box
    /// diagonal.
    pub divergence_limit: Option<f64>,
}

impl DynamicsOptions {
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            rayleigh: (0.0, 0.0),
            lumped_mass: false,
            tolerance: 1e-8,
            max_iterations: 30,
            modified_newton: false,
            max_step_halvings: 0,
            divergence_limit: None,
        }
    }

    fn validate(&self) -> Result<()> {
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(CoroError::Value {
                name: "dt",
                value: self.dt,
                reason: "must be finite and > 0".into(),
            });
        }
        let (a, b) = self.rayleigh;
        if !(a >= 0.0 && b >= 0.0 && a.is_finite() && b.is_finite()) {
            return Err(CoroError::Invalid {
                name: "rayleigh",
                reason: format!("coefficients must be finite and >= 0, got ({a}, {b})"),
            });
        }
        if !(self.tolerance > 0.0 && self.tolerance.is_finite()) {
            return Err(CoroError::Value {
                name: "tolerance",
                value: self.tolerance,
                reason: "must be finite and > 0".into(),
            });
        }
        if self.max_iterations == 0 {
            return Err(CoroError::Value {
                name: "max_iterations",
                value: 0.0,
                reason: "must be >= 1".into(),
            });
        }
        Ok(())
    }
}

/// Energies at the current time (J).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energies {
    pub kinetic: f64,
    pub strain: f64,
    /// Work done by the external loads since the initial state.
    pub external_work: f64,
    /// Energy dissipated by the Rayleigh damping since the initial state.
    pub damping_work: f64,
}

impl Energies {
    /// `K + U + D − W`: constant for an exact integration.
    pub fn balance(&self) -> f64 {
        self.kinetic + self.strain + self.damping_work - self.external_work
    }
}

/// What one step took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Corrector (Newton) iterations.
    pub iterations: usize,
    /// Final residual norm.
    pub residual_norm: f64,
}

/// Per-scheme history.
pub(crate) enum History {
    EnergyConserving {
        /// `T_t` of every element.
        t_prev: Vec<Mat24>,
        /// `f_L,t` of every element.
        fl_prev: Vec<Vec24>,
        /// `f_i,m−` (free DOFs).
        fi_mid_prev: Vec<f64>,
        /// Whether the system's LU holds `K̄_T,m−` (paper eq. 6).
        tangent_ready: bool,
    },
    Newmark {
        /// `p̈_t` (free), computed at the first step when not given.
        acceleration: Option<Vec<f64>>,
        /// `f_ext,t` (free) for the trapezoidal work.
        load_prev: Option<Vec<f64>>,
    },
    Linear {
        cholesky: Box<SparseCholesky>,
        /// Total displacement p (free; small-rotation components).
        p: Vec<f64>,
        acceleration: Option<Vec<f64>>,
        load_prev: Option<Vec<f64>>,
    },
}

/// A structural time integration, advanced one step at a time.
pub struct Dynamics {
    pub(crate) scheme: Scheme,
    pub(crate) options: DynamicsOptions,
    pub(crate) system: NonlinearSystem,
    /// Free × free mass and initial linear stiffness (same pattern as the tangent).
    pub(crate) mass: SparseColMat<usize, f64>,
    pub(crate) k0: SparseColMat<usize, f64>,
    /// `mass` and `k0` for products ([`RowProduct`]).
    pub(crate) mass_product: RowProduct,
    pub(crate) k0_product: RowProduct,
    pub(crate) state: NodalState,
    /// Free-DOF velocity.
    pub(crate) velocity: Vec<f64>,
    pub(crate) time: f64,
    pub(crate) steps: usize,
    pub(crate) energies: Energies,
    pub(crate) history: History,
    pub(crate) divergence_limit: f64,
    pub(crate) halvings: usize,
}

/// What a failed halved step restores.
struct Snapshot {
    state: NodalState,
    velocity: Vec<f64>,
    energies: Energies,
    history: History,
}

impl std::fmt::Debug for Dynamics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dynamics")
            .field("scheme", &self.scheme)
            .field("time", &self.time)
            .field("steps", &self.steps)
            .finish()
    }
}

/// A constant sparse matrix kept for products `A x` only (the mass, the initial stiffness): row by
/// row, with the exact zeros of the assembled pattern dropped (that pattern is the tangent's, six
/// DOFs per node pair, while a flat shell's consistent mass couples translations with translations
/// and rotations with rotations only). Each entry of `A x` is one dot product: no scatter.
#[derive(Debug, Clone)]
pub(crate) struct RowProduct {
    row_ptr: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
}

impl RowProduct {
    pub(crate) fn new(a: &SparseColMat<usize, f64>) -> Self {
        let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
        let n = a.nrows();
        let mut count = vec![0usize; n + 1];
        for k in 0..v.len() {
            if v[k] != 0.0 {
                count[ri[k] + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let row_ptr = count.clone();
        let mut next = count;
        let nnz = row_ptr[n];
        let mut col = vec![0u32; nnz];
        let mut val = vec![0.0; nnz];
        for j in 0..a.ncols() {
            for k in cp[j]..cp[j + 1] {
                if v[k] != 0.0 {
                    let i = ri[k];
                    col[next[i]] = j as u32;
                    val[next[i]] = v[k];
                    next[i] += 1;
                }
            }
        }
        Self { row_ptr, col, val }
    }

    /// `A x`.
    pub(crate) fn apply(&self, x: &[f64]) -> Vec<f64> {
        (0..self.row_ptr.len() - 1)
            .map(|i| {
                let r = self.row_ptr[i]..self.row_ptr[i + 1];
                self.col[r.clone()]
                    .iter()
                    .zip(&self.val[r])
                    .map(|(&j, v)| v * x[j as usize])
                    .sum()
            })
            .collect()
    }
}

/// `K ← K · diag(I, T_s(Δθₐ))` on an element block (see [`Dynamics::increment_tangents`]).
pub(crate) fn to_increment_coordinates(
    k: &mut Mat24,
    conn: &[usize; 4],
    ts: &[nalgebra::Matrix3<f64>],
) {
    for a in 0..4 {
        let t = ts[conn[a]];
        if t == nalgebra::Matrix3::identity() {
            continue;
        }
        let cols = k.fixed_view::<24, 3>(0, 6 * a + 3) * t;
        k.fixed_view_mut::<24, 3>(0, 6 * a + 3).copy_from(&cols);
    }
}

pub(crate) use crate::solver::{dot, norm};

/// What a scheme's corrector computes at one iterate `Δp`: the residual `g(Δp)`, the scale its
/// tolerance is relative to, the model's round-off floor, and what the scheme keeps of the iterate
/// (end state, velocities, forces) for its factorisation and, once converged, its step.
pub(crate) struct Evaluation<T> {
    pub residual: Vec<f64>,
    pub reference: f64,
    pub floor: f64,
    pub keep: T,
}

/// Why an evaluation of the residual stopped: `Retry` ends the Newton iterations from this predictor
/// (the next one is tried), `Abort` ends the step with the error.
pub(crate) enum Stop {
    Retry(CoroError),
    Abort(CoroError),
}

/// The Newton corrector both nonlinear schemes share (energy-conserving, paper eqs. 11–14; Newmark).
///
/// From each predictor of `starts` in turn: evaluate `g(Δp)`; stop when `‖g‖ ≤ tol · reference` or
/// `‖g‖` reaches the model's round-off floor; otherwise factorise the scheme's tangent at the iterate
/// (`factorise`) and step `Δp ← Δp − K̄⁻¹ g`, at most `max_iterations` times. With `modified_first`,
/// on the first predictor the factorisation in hand (a stale one, of an earlier step) is kept: the
/// predictor's correction is a plain step, the next ones are Anderson-accelerated
/// ([`crate::solver::anderson`]), while the last iteration's contraction ρ predicts convergence in
/// at most [`ANDERSON_REFRESH_COST`] more iterations (`ln(tol / ‖g‖) / ln ρ`) and for at most
/// [`ANDERSON_MAX_STEPS`] iterations (the step that builds the first difference only has to stay
/// bounded). Then the tangent is refactorised, and that factorisation kept while each iteration cuts
/// `‖g‖` by [`MODIFIED_NEWTON_CONTRACTION`] (modified Newton). A failed predictor passes to the next;
/// the last failure is returned when all fail. The report counts the iterations of every attempt.
pub(crate) fn newton_corrector<T>(
    d: &mut Dynamics,
    starts: Vec<Vec<f64>>,
    modified_first: bool,
    mut evaluate: impl FnMut(&mut Dynamics, &[f64]) -> std::result::Result<Evaluation<T>, Stop>,
    mut factorise: impl FnMut(&mut Dynamics, &[f64], &T) -> Result<()>,
) -> Result<(Vec<f64>, T, StepInfo)> {
    let mut spent = 0;
    let mut last_error = None;
    for (attempt, start) in starts.into_iter().enumerate() {
        let mut dp = start;
        let mut iteration = 0;
        let modified = modified_first && attempt == 0;
        let mut gn_prev = f64::INFINITY;
        // the stale-tangent phase: its accelerator and iterations (None once refactorised)
        let mut stale = modified.then(|| Anderson::new(ANDERSON_DEPTH));
        let mut stale_steps = 0usize;
        let outcome = loop {
            let ev = match evaluate(d, &dp) {
                Ok(ev) => ev,
                Err(Stop::Retry(e)) => break Err(e),
                Err(Stop::Abort(e)) => return Err(e),
            };
            let gn = norm(&ev.residual);
            if !gn.is_finite() {
                break Err(CoroError::Diverged {
                    step: d.steps + 1,
                    reason: "non-finite residual".into(),
                });
            }
            if gn <= d.options.tolerance * ev.reference || gn <= ev.floor {
                let info = StepInfo {
                    iterations: spent + iteration,
                    residual_norm: gn,
                };
                break Ok((dp, ev.keep, info));
            }
            if iteration >= d.options.max_iterations {
                break Err(CoroError::NotConverged {
                    step: d.steps + 1,
                    iteration,
                    residual_norm: gn,
                });
            }
            iteration += 1;
            // iterations the last contraction predicts to the tolerance
            let target = (d.options.tolerance * ev.reference).max(ev.floor);
            let ratio = gn / gn_prev;
            let predicted = (target / gn).ln() / ratio.ln();
            let keep = match &stale {
                // at the predictor; after the plain step that builds the first difference
                Some(_) if stale_steps == 0 => true,
                Some(_) if stale_steps == 2 => ratio <= 1.5,
                Some(_) => {
                    stale_steps < ANDERSON_MAX_STEPS
                        && ratio < 1.0
                        && predicted <= ANDERSON_REFRESH_COST
                }
                None => modified && ratio <= MODIFIED_NEWTON_CONTRACTION,
            };
            gn_prev = gn;
            if !keep {
                stale = None;
                if let Err(e) = factorise(d, &dp, &ev.keep) {
                    break Err(e);
                }
            }
            let mut delta: Vec<f64> = ev.residual.iter().map(|v| -v).collect();
            if let Err(e) = d.system.solve_in_place(&mut delta) {
                break Err(e);
            }
            match &mut stale {
                Some(acc) if stale_steps > 0 => dp = acc.next(&dp, &delta),
                // the predictor's correction (the history starts from its result, inside the
                // corrector's linear range), and every step on a fresh factorisation: plain
                _ => {
                    for (x, y) in dp.iter_mut().zip(&delta) {
                        *x += y;
                    }
                }
            }
            if stale.is_some() {
                stale_steps += 1;
            }
        };
        spent += iteration;
        match outcome {
            Ok(v) => return Ok(v),
            Err(e) => last_error = Some(e),
        }
    }
    Err(last_error.unwrap_or(CoroError::NotConverged {
        step: d.steps + 1,
        iteration: spent,
        residual_norm: f64::NAN,
    }))
}

impl Dynamics {
    /// Build an integrator on `system` (model + supports). Starts at rest in the undeformed state at
    /// t = 0; call [`Dynamics::set_state`] for other initial conditions.
    pub fn new(
        mut system: NonlinearSystem,
        scheme: Scheme,
        options: DynamicsOptions,
    ) -> Result<Self> {
        options.validate()?;
        let model = system.shared_model();
        let mass = system.assembler_mut().linear_mass(
            model.mesh(),
            model.section(),
            options.lumped_mass,
        )?;
        let k0 = system.assembler_mut().linear_stiffness(
            model.mesh(),
            model.section(),
            model.drilling_factor(),
        )?;
        let n_free = system.assembler().n_free();
        let history = match scheme {
            Scheme::EnergyConserving => History::EnergyConserving {
                t_prev: Vec::new(),
                fl_prev: Vec::new(),
                fi_mid_prev: Vec::new(),
                tangent_ready: false,
            },
            Scheme::Newmark => History::Newmark {
                acceleration: None,
                load_prev: None,
            },
            Scheme::LinearNewmark => {
                let dt = options.dt;
                let (a, b) = options.rayleigh;
                // K_eff = K₀ + (4/Δt² + 2a/Δt) M + (2b/Δt) K₀ — symmetric positive definite.
                let mut keff = k0.clone();
                let cm = 4.0 / (dt * dt) + 2.0 * a / dt;
                let ck = 1.0 + 2.0 * b / dt;
                for ((v, m), k) in keff.val_mut().iter_mut().zip(mass.val()).zip(k0.val()) {
                    *v = ck * k + cm * m;
                }
                let mut cholesky =
                    SparseCholesky::analyse(keff.symbolic(), "Newmark effective stiffness")?;
                cholesky.factorise(keff.as_ref())?;
                History::Linear {
                    cholesky: Box::new(cholesky),
                    p: vec![0.0; n_free],
                    acceleration: None,
                    load_prev: None,
                }
            }
        };
        let divergence_limit = options.divergence_limit.unwrap_or_else(|| {
            let nodes = model.mesh().nodes();
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for p in nodes {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let d = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2))
                .sqrt();
            1000.0 * d.max(1e-300)
        });
        let n_nodes = model.n_nodes();
        let mut dynamics = Self {
            scheme,
            options,
            system,
            mass_product: RowProduct::new(&mass),
            k0_product: RowProduct::new(&k0),
            mass,
            k0,
            state: NodalState::undeformed(n_nodes),
            velocity: vec![0.0; n_free],
            time: 0.0,
            steps: 0,
            energies: Energies::default(),
            history,
            divergence_limit,
            halvings: 0,
        };
        dynamics.reset_history()?;
        Ok(dynamics)
    }

    /// Set the state (full-length node-major arrays, 6 per node: translations and rotation vectors;
    /// velocities: translational and angular). Time, step count and work accumulators restart at 0.
    /// Entries on fixed DOFs of `velocity` are ignored; those of `displacement` are kept (a
    /// prescribed support displacement).
    pub fn set_state(&mut self, displacement: &[f64], velocity: &[f64]) -> Result<()> {
        let n = self.system.model().n_dofs();
        if displacement.len() != n {
            return Err(CoroError::Shape {
                what: "displacement",
                expected: n,
                got: displacement.len(),
            });
        }
        if velocity.len() != n {
            return Err(CoroError::Shape {
                what: "velocity",
                expected: n,
                got: velocity.len(),
            });
        }
        if velocity.iter().any(|v| !v.is_finite()) {
            return Err(CoroError::NonFinite("velocity"));
        }
        self.state = NodalState::from_dofs(displacement)?;
        self.velocity = self.system.assembler().to_free(velocity);
        if let History::Linear { p, .. } = &mut self.history {
            *p = self.system.assembler().to_free(displacement);
        }
        self.time = 0.0;
        self.steps = 0;
        self.energies = Energies::default();
        self.reset_history()
    }

    /// Set the state from a [`NodalState`] (e.g. a converged static solution) and a full velocity.
    pub fn set_nodal_state(&mut self, state: NodalState, velocity: &[f64]) -> Result<()> {
        let d = state.to_dofs();
        self.set_state(&d, velocity)?;
        if self.scheme != Scheme::LinearNewmark {
            // Keep the exact rotation matrices (rotation vectors wrap at π).
            self.state = state;
            self.reset_history()?;
        }
        Ok(())
    }

    /// Recompute the scheme's start-up data from the current state (t = 0 quantities).
    fn reset_history(&mut self) -> Result<()> {
        match &mut self.history {
            History::EnergyConserving {
                t_prev,
                fl_prev,
                fi_mid_prev,
                tangent_ready,
            } => {
                let model = self.system.shared_model();
                let n_el = model.mesh().n_elements();
                t_prev.clear();
                fl_prev.clear();
                let mut fi = vec![0.0; model.n_dofs()];
                for e in 0..n_el {
                    let kin = model.element_kinematics(e, &self.state);
                    if !kin.is_finite() {
                        return Err(CoroError::Diverged {
                            step: 0,
                            reason: format!("element {e} collapsed in the initial state"),
                        });
                    }
                    let fl = model.element_local_stiffness(e) * kin.p_local;
                    model.scatter(e, &kin.internal_force(&fl), &mut fi);
                    t_prev.push(kin.t);
                    fl_prev.push(fl);
                }
                *fi_mid_prev = self.system.assembler().to_free(&fi);
                *tangent_ready = false;
            }
            History::Newmark {
                acceleration,
                load_prev,
            } => {
                *acceleration = None;
                *load_prev = None;
            }
            History::Linear {
                acceleration,
                load_prev,
                ..
            } => {
                *acceleration = None;
                *load_prev = None;
            }
        }
        self.energies.kinetic = 0.5 * dot(&self.velocity, &self.mass_product.apply(&self.velocity));
        self.energies.strain = self.strain_energy();
        Ok(())
    }

    /// Advance one step with the external load `loads` — for the energy-conserving scheme the
    /// mid-step load `f_e,m+` (paper eq. 5), for Newmark the load at t + Δt.
    pub fn step(&mut self, loads: &LoadCase) -> Result<StepInfo> {
        loads.validate(self.system.model())?;
        let info = self.step_with_halvings(loads, self.options.max_step_halvings)?;
        self.steps += 1;
        self.time = self.steps as f64 * self.options.dt;
        Ok(info)
    }

    /// How many failed steps were retried in halves ([`DynamicsOptions::max_step_halvings`]).
    pub fn step_halvings(&self) -> usize {
        self.halvings
    }

    fn raw_step(&mut self, loads: &LoadCase) -> Result<StepInfo> {
        match self.scheme {
            Scheme::EnergyConserving => energy_conserving::step(self, loads),
            Scheme::Newmark => newmark::step_nonlinear(self, loads),
            Scheme::LinearNewmark => newmark::step_linear(self, loads),
        }
    }

    /// One step of the current Δt; on a corrector failure, two of Δt/2 (recursively, `depth` levels),
    /// the state restored to the start of the step if those fail as well.
    fn step_with_halvings(&mut self, loads: &LoadCase, depth: usize) -> Result<StepInfo> {
        let err = match self.raw_step(loads) {
            Ok(info) => return Ok(info),
            Err(e @ (CoroError::NotConverged { .. } | CoroError::Diverged { .. })) => e,
            Err(e) => return Err(e),
        };
        // Both nonlinear schemes write the state, velocity, energies and history only once a step
        // has converged (the energy-conserving one puts its history back on failure), so the start
        // of the step that the halves may have to restore is taken now, after the failure, rather
        // than copied before every step (the T of every element, 4.6 KB each).
        let snapshot = if depth > 0 { self.snapshot() } else { None };
        let Some(snap) = snapshot else {
            return Err(err);
        };
        let dt = self.options.dt;
        self.options.dt = 0.5 * dt;
        self.invalidate_tangent();
        let halves = (|| -> Result<StepInfo> {
            let a = self.step_with_halvings(loads, depth - 1)?;
            let b = self.step_with_halvings(loads, depth - 1)?;
            Ok(StepInfo {
                iterations: a.iterations + b.iterations,
                residual_norm: b.residual_norm,
            })
        })();
        self.options.dt = dt;
        self.invalidate_tangent();
        self.halvings += 1;
        match halves {
            Ok(info) => Ok(info),
            Err(_) => {
                self.restore(snap);
                Err(err)
            }
        }
    }

    /// State, velocity, energies and history of a nonlinear scheme (None for the linear one).
    fn snapshot(&self) -> Option<Snapshot> {
        let history = match &self.history {
            History::EnergyConserving {
                t_prev,
                fl_prev,
                fi_mid_prev,
                ..
            } => History::EnergyConserving {
                t_prev: t_prev.clone(),
                fl_prev: fl_prev.clone(),
                fi_mid_prev: fi_mid_prev.clone(),
                tangent_ready: false,
            },
            History::Newmark {
                acceleration,
                load_prev,
            } => History::Newmark {
                acceleration: acceleration.clone(),
                load_prev: load_prev.clone(),
            },
            History::Linear { .. } => return None,
        };
        Some(Snapshot {
            state: self.state.clone(),
            velocity: self.velocity.clone(),
            energies: self.energies,
            history,
        })
    }

    fn restore(&mut self, s: Snapshot) {
        self.state = s.state;
        self.velocity = s.velocity;
        self.energies = s.energies;
        self.history = s.history;
    }

    /// The factorised corrector matrix holds Δt (2M/Δt² …): after a change of Δt it must be rebuilt.
    fn invalidate_tangent(&mut self) {
        if let History::EnergyConserving { tangent_ready, .. } = &mut self.history {
            *tangent_ready = false;
        }
    }

    pub fn scheme(&self) -> Scheme {
        self.scheme
    }
    pub fn options(&self) -> &DynamicsOptions {
        &self.options
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn steps(&self) -> usize {
        self.steps
    }
    /// Tangent factorisations so far (cost diagnostics, e.g. of modified Newton).
    pub fn factorisations(&self) -> usize {
        self.system.factorisations()
    }

    pub fn energies(&self) -> Energies {
        self.energies
    }
    pub fn system(&self) -> &NonlinearSystem {
        &self.system
    }
    /// The nodal state (translations, rotation matrices).
    pub fn state(&self) -> &NodalState {
        &self.state
    }
    /// Full-length displacement (translations and rotation vectors; the linear scheme returns its
    /// small-rotation components).
    pub fn displacement(&self) -> Vec<f64> {
        match &self.history {
            History::Linear { p, .. } => self.system.assembler().to_full(p),
            _ => self.state.to_dofs(),
        }
    }
    /// Full-length velocity (zeros on fixed DOFs).
    pub fn velocity(&self) -> Vec<f64> {
        self.system.assembler().to_full(&self.velocity)
    }
    /// The free × free mass matrix.
    pub fn mass(&self) -> &SparseColMat<usize, f64> {
        &self.mass
    }
    /// The free × free initial linear stiffness.
    pub fn initial_stiffness(&self) -> &SparseColMat<usize, f64> {
        &self.k0
    }

    /// Strain energy of the current state.
    pub fn strain_energy(&self) -> f64 {
        match &self.history {
            History::Linear { p, .. } => 0.5 * dot(p, &self.k0_product.apply(p)),
            _ => self.system.model().strain_energy(&self.state),
        }
    }

    /// `C x` for the Rayleigh damping (free DOFs).
    pub(crate) fn damping_times(&self, x: &[f64]) -> Vec<f64> {
        let (a, b) = self.options.rayleigh;
        let mut y = vec![0.0; x.len()];
        if a != 0.0 {
            for (yi, mi) in y.iter_mut().zip(self.mass_product.apply(x)) {
                *yi += a * mi;
            }
        }
        if b != 0.0 {
            for (yi, ki) in y.iter_mut().zip(self.k0_product.apply(x)) {
                *yi += b * ki;
            }
        }
        y
    }

    /// Divergence guard: a non-finite state or a translation beyond the limit.
    pub(crate) fn check_divergence(&self, state: &NodalState, velocity: &[f64]) -> Result<()> {
        let step = self.steps + 1;
        if !state.is_finite() || velocity.iter().any(|v| !v.is_finite()) {
            return Err(CoroError::Diverged {
                step,
                reason: "non-finite displacement or velocity".into(),
            });
        }
        let m = state.max_translation();
        if m > self.divergence_limit {
            return Err(CoroError::Diverged {
                step,
                reason: format!(
                    "translation {m:.3e} m exceeds the divergence limit {:.3e} m",
                    self.divergence_limit
                ),
            });
        }
        Ok(())
    }

    /// `T_s(Δθₐ)` of every node for the step increment `dp` (free DOFs): the unknowns are the
    /// rotation-vector increments `Δθ` (`R = exp([Δθ]×) R_t`), while element tangents are in spins, and
    /// `δω = T_s(Δθ) δΔθ` (`rotation::tangent_operator`). Right-multiplying the rotational columns by it
    /// makes the corrector's Newton exact, hence quadratic (without it, fast drilling/torsion
    /// oscillations of thin plates slowed the corrector to ~10 iterations a step and could stall it).
    pub(crate) fn increment_tangents(&self, dp: &[f64]) -> Vec<nalgebra::Matrix3<f64>> {
        let full = self.system.assembler().to_full(dp);
        (0..self.state.n_nodes())
            .map(|i| {
                crate::rotation::tangent_operator(&nalgebra::Vector3::new(
                    full[6 * i + 3],
                    full[6 * i + 4],
                    full[6 * i + 5],
                ))
            })
            .collect()
    }

    /// `p_t ⊕ Δp`: translations add, rotations `exp([Δθ]×) R_t` (free-DOF increment).
    pub(crate) fn advance(&self, base: &NodalState, dp: &[f64]) -> NodalState {
        let mut s = base.clone();
        self.system.apply_free_increment(&mut s, dp, 1.0);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problems::clamped_square_plate;

    /// The row-wise product drops the pattern's exact zeros and gives `A x` to round-off: the plate's
    /// consistent mass (translations couple with translations, rotations with rotations only) keeps
    /// well under half of its pattern.
    #[test]
    fn row_product_equals_the_sparse_product_without_the_zeros() {
        let (model, fixed) = clamped_square_plate(4).unwrap();
        let system = NonlinearSystem::new(model, &fixed).unwrap();
        let d =
            Dynamics::new(system, Scheme::EnergyConserving, DynamicsOptions::new(1e-3)).unwrap();
        for a in [&d.mass, &d.k0] {
            let p = RowProduct::new(a);
            let x: Vec<f64> = (0..a.ncols()).map(|j| (0.37 * j as f64).sin()).collect();
            let mut y = vec![0.0; a.nrows()];
            let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
            for j in 0..a.ncols() {
                for k in cp[j]..cp[j + 1] {
                    y[ri[k]] += v[k] * x[j];
                }
            }
            let got = p.apply(&x);
            let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (g, w) in got.iter().zip(&y) {
                assert!((g - w).abs() <= 1e-13 * scale, "{g} {w}");
            }
            assert_eq!(p.val.len(), v.iter().filter(|&&w| w != 0.0).count());
        }
        let kept = RowProduct::new(&d.mass).val.len() as f64 / d.mass.val().len() as f64;
        eprintln!("the mass keeps {kept:.3} of its pattern");
        assert!(kept < 0.5, "the mass keeps {kept:.2} of its pattern");
    }
}
