//! Load-stepped Newton–Raphson and arc length for the corotational model (see solver/mod.rs).
//!
//! The static equilibrium `r(v, λ) = f_int(v) − λ f_ext(v) = 0` (paper eq. 4 without inertia) is
//! solved on the free DOFs with the consistent tangent `K = K_T − λ ∂f_ext/∂v` (paper eq. 3 plus the
//! load stiffness of follower pressure and eq. 17 forces). Increments are spins: translations add,
//! rotations update `R ← exp([δθ]×) R`.
//!
//! - [`solve_static`]: load factors λₖ = k/steps; within a step plain Newton (quadratic convergence),
//!   retried with Crisfield's energy line search when it fails, then bisected (up to `max_bisections`
//!   times) before giving up with [`CoroError::NotConverged`] `{ step, iteration, residual_norm }`.
//! - [`solve_static_arc_length`]: Crisfield's cylindrical arc length (Crisfield 1981; Crisfield 1991,
//!   vol. 1 §9.3) on the translational DOFs, for limit points and snap-through.
//!
//! Every linear solve uses a sparse LU of the tangent (not symmetric in general), its symbolic analysis
//! done once per mesh ([`NonlinearSystem::new`]) and only the numeric factorisation repeated: the
//! unpivoted supernodal LU of [`crate::solver::lu`] on the Cholesky structure (fast), falling back to faer's
//! pivoting `Lu::try_new_with_symbolic` (its `SymbolicLu` built on first need) if a pivot vanishes.

use std::sync::Arc;

use faer::sparse::SparseColMat;

use crate::assembly::Assembler;
use crate::corotation::{CorotationalModel, Mat24, NodalState};
use crate::error::{CoroError, Result};
use crate::loads::LoadCase;
use crate::solver::linear::SparseLu;
use crate::solver::lu::StructuredLu;
use crate::solver::{dot, norm};

/// A corotational model on a fixed support set: the assembler (pattern built once), the tangent
/// buffer and the sparse LU whose symbolic analysis is reused for every factorisation.
pub struct NonlinearSystem {
    model: Arc<CorotationalModel>,
    assembler: Assembler,
    matrix: SparseColMat<usize, f64>,
    /// Unpivoted supernodal LU on the Cholesky structure (the fast path).
    lu: StructuredLu,
    /// faer's pivoting sparse LU, analysed on first need (a vanishing pivot of the fast path).
    pivoted: Option<SparseLu>,
    use_pivoted: bool,
    owners: Vec<Option<usize>>,
    factorisations: usize,
    /// [`Assembler::pattern_id`] of the assembler that built `matrix`.
    pattern_id: u64,
}

impl std::fmt::Debug for NonlinearSystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NonlinearSystem")
            .field("n_free", &self.assembler.n_free())
            .finish()
    }
}

impl NonlinearSystem {
    /// Number the free DOFs (`fixed`: length 6·n_nodes), build the pattern and analyse the LU once.
    pub fn new(model: Arc<CorotationalModel>, fixed: &[bool]) -> Result<Self> {
        let mut assembler = Assembler::new(model.mesh(), fixed)?;
        let matrix = assembler.assemble_matrix(|_| Mat24::zeros());
        let node_of: Vec<usize> = assembler.free_dofs().iter().map(|g| g / 6).collect();
        let lu = StructuredLu::analyse_nodal(matrix.symbolic(), &node_of, model.mesh().nodes())?;
        let owners = LoadCase::owners(&model);
        let pattern_id = assembler.pattern_id();
        Ok(Self {
            model,
            assembler,
            matrix,
            lu,
            pivoted: None,
            use_pivoted: false,
            owners,
            factorisations: 0,
            pattern_id,
        })
    }

    pub fn model(&self) -> &CorotationalModel {
        &self.model
    }
    pub fn shared_model(&self) -> Arc<CorotationalModel> {
        self.model.clone()
    }
    pub fn assembler(&self) -> &Assembler {
        &self.assembler
    }
    pub fn assembler_mut(&mut self) -> &mut Assembler {
        &mut self.assembler
    }
    /// The last assembled system matrix (free × free).
    pub fn matrix(&self) -> &SparseColMat<usize, f64> {
        &self.matrix
    }
    /// How many matrices this system has factorised (cost diagnostics).
    pub fn factorisations(&self) -> usize {
        self.factorisations
    }
    /// Which element carries each node's nodal load stiffness (see `LoadCase::element_load_stiffness`).
    pub fn owners(&self) -> &[Option<usize>] {
        &self.owners
    }

    /// Assemble `Σₑ block(e)` plus `Σ cᵢ Aᵢ` (matrices of this assembler's pattern) and factorise it.
    pub fn factorise_with<F>(
        &mut self,
        block: F,
        extra: &[(f64, &SparseColMat<usize, f64>)],
    ) -> Result<()>
    where
        F: Fn(usize) -> Result<Mat24> + Sync,
    {
        if self.assembler.pattern_id() == self.pattern_id {
            // `matrix` was built by this assembler (or a clone): same pattern
            self.assembler
                .assemble_values_into(block, self.matrix.val_mut())?;
        } else {
            self.assembler
                .assemble_matrix_into(block, &mut self.matrix)?;
        }
        for (c, a) in extra {
            if a.val().len() != self.matrix.val().len() {
                return Err(CoroError::Invalid {
                    name: "extra matrix",
                    reason: "pattern differs from the assembler's".into(),
                });
            }
            for (v, w) in self.matrix.val_mut().iter_mut().zip(a.val()) {
                *v += c * w;
            }
        }
        self.factorise_matrix()
    }

    /// Factorise the assembled matrix: unpivoted supernodal LU, or faer's pivoting LU when a pivot
    /// vanishes (indefinite tangents near limit points can do that).
    fn factorise_matrix(&mut self) -> Result<()> {
        self.factorisations += 1;
        // `matrix` keeps the pattern the LU was analysed on (built once in `new`, refilled in place)
        match self.lu.factorise_values(self.matrix.val()) {
            Ok(()) => {
                self.use_pivoted = false;
                Ok(())
            }
            Err(CoroError::Factorisation { .. }) => {
                if self.pivoted.is_none() {
                    self.pivoted = Some(SparseLu::analyse(
                        self.matrix.symbolic(),
                        "tangent stiffness",
                    )?);
                }
                let Some(p) = self.pivoted.as_mut() else {
                    return Err(CoroError::Invalid {
                        name: "lu",
                        reason: "pivoting LU unavailable".into(),
                    });
                };
                p.factorise(self.matrix.as_ref())?;
                self.use_pivoted = true;
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    /// Factorise the static tangent `K_T − λ ∂f_ext/∂v` (+ `extra`) in `state`.
    pub fn factorise_tangent(
        &mut self,
        state: &NodalState,
        loads: Option<(&LoadCase, f64)>,
        extra: &[(f64, &SparseColMat<usize, f64>)],
    ) -> Result<()> {
        let model = self.model.clone();
        let owners = std::mem::take(&mut self.owners);
        let result = self.factorise_with(
            |e| {
                let mut k = model.element_tangent(e, state)?;
                if let Some((lc, lambda)) = loads {
                    if let Some(kl) = lc.element_load_stiffness(&model, state, e, &owners) {
                        k -= kl * lambda;
                    }
                }
                Ok(k)
            },
            extra,
        );
        self.owners = owners;
        result
    }

    /// Solve with the last factorisation, in place (free-DOF vector).
    pub fn solve_in_place(&self, rhs: &mut [f64]) -> Result<()> {
        match (&self.pivoted, self.use_pivoted) {
            (Some(p), true) => p.solve_in_place(rhs),
            _ => self.lu.solve_in_place(rhs),
        }
    }

    /// Free-DOF internal force and the strain energy.
    pub fn internal_force_free(&self, state: &NodalState) -> Result<(Vec<f64>, f64)> {
        let (f, u) = self.model.internal_force(state)?;
        Ok((self.assembler.to_free(&f), u))
    }

    /// Apply a free-DOF increment (spins for rotations) to `state`.
    pub fn apply_free_increment(&self, state: &mut NodalState, delta_free: &[f64], scale: f64) {
        let mut full = self.assembler.to_full(delta_free);
        if scale != 1.0 {
            full.iter_mut().for_each(|v| *v *= scale);
        }
        state.apply_increment(&full);
    }
}

/// Options of the static solvers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticOptions {
    /// Load steps (Newton) or maximum number of arc-length steps.
    pub steps: usize,
    /// Relative residual tolerance ‖r‖ ≤ tol · max(‖λ f_ext‖, ‖f_int‖).
    pub tolerance: f64,
    /// Newton iterations per (sub)step.
    pub max_iterations: usize,
    /// Retry a failed (sub)step with Crisfield's line search before bisecting it.
    pub line_search: bool,
    /// Bisections of a failing load step before [`CoroError::NotConverged`].
    pub max_bisections: usize,
}

impl Default for StaticOptions {
    fn default() -> Self {
        Self {
            steps: 10,
            tolerance: 1e-8,
            max_iterations: 30,
            line_search: true,
            max_bisections: 6,
        }
    }
}

impl StaticOptions {
    fn validate(&self) -> Result<()> {
        if self.steps == 0 {
            return Err(CoroError::Value {
                name: "steps",
                value: 0.0,
                reason: "must be >= 1".into(),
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

/// A converged equilibrium point.
#[derive(Debug, Clone)]
pub struct StaticStep {
    pub load_factor: f64,
    /// Newton iterations spent on this step (all bisected substeps together).
    pub iterations: usize,
    /// Final residual norm (free DOFs).
    pub residual_norm: f64,
    pub state: NodalState,
}

/// Residual `f_int − λ f_ext` on the free DOFs and the reference norm for convergence.
fn residual(
    system: &NonlinearSystem,
    state: &NodalState,
    loads: &LoadCase,
    lambda: f64,
) -> Result<(Vec<f64>, f64)> {
    let (fi, _) = system.internal_force_free(state)?;
    let fe = system
        .assembler
        .to_free(&loads.force(system.model(), state)?);
    let mut r = fi.clone();
    for (ri, fi) in r.iter_mut().zip(&fe) {
        *ri -= lambda * fi;
    }
    let reference = (norm(&fe) * lambda.abs()).max(norm(&fi));
    Ok((r, reference))
}

/// Converged when `‖r‖ ≤ tol · reference` or below the round-off floor of the model.
fn converged(
    system: &NonlinearSystem,
    state: &NodalState,
    rn: f64,
    reference: f64,
    tol: f64,
) -> bool {
    rn <= tol * reference.max(1e-300) || rn <= system.model().residual_floor(state)
}

struct NewtonFailure {
    iteration: usize,
    residual_norm: f64,
}

/// Newton iterations at fixed λ from `state` (modified in place). Returns the iterations used.
fn newton_at(
    system: &mut NonlinearSystem,
    state: &mut NodalState,
    loads: &LoadCase,
    lambda: f64,
    options: &StaticOptions,
) -> std::result::Result<(usize, f64), NewtonFailure> {
    let fail = |it: usize, r: f64| NewtonFailure {
        iteration: it,
        residual_norm: r,
    };
    let (mut r, mut reference) =
        residual(system, state, loads, lambda).map_err(|_| fail(0, f64::NAN))?;
    let mut rn = norm(&r);
    for it in 0..=options.max_iterations {
        if converged(system, state, rn, reference, options.tolerance) {
            return Ok((it, rn));
        }
        if it == options.max_iterations {
            break;
        }
        if system
            .factorise_tangent(state, Some((loads, lambda)), &[])
            .is_err()
        {
            return Err(fail(it + 1, rn));
        }
        let mut delta: Vec<f64> = r.iter().map(|v| -v).collect();
        if system.solve_in_place(&mut delta).is_err() {
            return Err(fail(it + 1, rn));
        }
        let (trial, rt, reft) = line_search(
            system,
            state,
            loads,
            lambda,
            &delta,
            &r,
            options.line_search,
        )
        .ok_or_else(|| fail(it + 1, rn))?;
        *state = trial;
        rn = norm(&rt);
        r = rt;
        reference = reft;
    }
    Err(fail(options.max_iterations, rn))
}

/// Crisfield's line search on the "energy" `s(α) = δ·r(v ⊕ αδ)` (Crisfield 1991, vol. 1 §9.5): the
/// full Newton step is kept unless it overshoots (`s(1)` of the other sign and `|s(1)| > 0.8 |s(0)|`),
/// in which case α is found by Illinois regula falsi on [0, 1] (at most 5 trials, α ≥ 0.05). A residual
/// norm test would be wrong here: a corotational predictor routinely raises ‖r‖ by orders of
/// magnitude (membrane stretch of a bending predictor) on the way to quadratic convergence. A
/// non-finite trial halves α. Returns the accepted state, its residual and reference norm.
fn line_search(
    system: &NonlinearSystem,
    state: &NodalState,
    loads: &LoadCase,
    lambda: f64,
    delta: &[f64],
    r0: &[f64],
    enabled: bool,
) -> Option<(NodalState, Vec<f64>, f64)> {
    let eval = |alpha: f64| -> Option<(NodalState, Vec<f64>, f64)> {
        let mut trial = state.clone();
        system.apply_free_increment(&mut trial, delta, alpha);
        let (rt, reft) = residual(system, &trial, loads, lambda).ok()?;
        if rt.iter().all(|v| v.is_finite()) {
            Some((trial, rt, reft))
        } else {
            None
        }
    };
    let mut alpha = 1.0;
    let mut full = None;
    for _ in 0..8 {
        full = eval(alpha);
        if full.is_some() {
            break;
        }
        alpha *= 0.5;
    }
    let full = full?;
    if !enabled {
        return Some(full);
    }
    let s0 = dot(delta, r0);
    let s1 = dot(delta, &full.1);
    if s0.is_nan() || s0 >= 0.0 || s1 <= 0.0 || s1.abs() <= 0.8 * s0.abs() {
        return Some(full);
    }
    // Bracketed overshoot: Illinois regula falsi for s(α) = 0 on [0, alpha].
    let (mut a_lo, mut s_lo, mut a_hi, mut s_hi) = (0.0, s0, alpha, s1);
    let mut best = full;
    let mut best_s = s1.abs();
    let mut side = 0i32;
    for _ in 0..5 {
        let a = (a_hi - s_hi * (a_hi - a_lo) / (s_hi - s_lo)).clamp(0.05 * alpha, a_hi);
        let Some(t) = eval(a) else { break };
        let s = dot(delta, &t.1);
        if s.abs() < best_s {
            best_s = s.abs();
            best = t;
        }
        if s.abs() <= 0.8 * s0.abs() {
            break;
        }
        if s > 0.0 {
            a_hi = a;
            s_hi = s;
            if side == 1 {
                s_lo *= 0.5;
            }
            side = 1;
        } else {
            a_lo = a;
            s_lo = s;
            if side == -1 {
                s_hi *= 0.5;
            }
            side = -1;
        }
    }
    Some(best)
}

/// Load-stepped Newton–Raphson from `initial` (undeformed when `None`) to λ = 1 in `options.steps`
/// equal steps; returns one [`StaticStep`] per load step.
pub fn solve_static(
    system: &mut NonlinearSystem,
    loads: &LoadCase,
    options: &StaticOptions,
    initial: Option<NodalState>,
) -> Result<Vec<StaticStep>> {
    options.validate()?;
    loads.validate(system.model())?;
    let mut state = initial.unwrap_or_else(|| NodalState::undeformed(system.model().n_nodes()));
    if state.n_nodes() != system.model().n_nodes() {
        return Err(CoroError::Shape {
            what: "initial state (nodes)",
            expected: system.model().n_nodes(),
            got: state.n_nodes(),
        });
    }
    let mut out = Vec::with_capacity(options.steps);
    let mut lambda = 0.0;
    for step in 1..=options.steps {
        let target = step as f64 / options.steps as f64;
        let mut iterations = 0;
        let mut last_norm;
        // Substeps: bisect the remaining increment when Newton fails.
        let mut dl = target - lambda;
        let mut bisections = 0;
        loop {
            let trial_lambda = (lambda + dl).min(target);
            // Plain Newton first (quadratic convergence); the line search only as a retry.
            let mut result = Err(NewtonFailure {
                iteration: 0,
                residual_norm: f64::NAN,
            });
            let mut trial = state.clone();
            let attempts: &[bool] = if options.line_search {
                &[false, true]
            } else {
                &[false]
            };
            for &with_search in attempts {
                trial = state.clone();
                let opts = StaticOptions {
                    line_search: with_search,
                    ..*options
                };
                result = newton_at(system, &mut trial, loads, trial_lambda, &opts);
                match &result {
                    Ok(_) => break,
                    Err(f) => iterations += f.iteration,
                }
            }
            match result {
                Ok((it, rn)) => {
                    iterations += it;
                    last_norm = rn;
                    state = trial;
                    lambda = trial_lambda;
                    if lambda >= target {
                        break;
                    }
                    dl = (target - lambda).min(2.0 * dl);
                }
                Err(f) => {
                    if bisections >= options.max_bisections {
                        return Err(CoroError::NotConverged {
                            step,
                            iteration: f.iteration,
                            residual_norm: f.residual_norm,
                        });
                    }
                    bisections += 1;
                    dl *= 0.5;
                }
            }
        }
        out.push(StaticStep {
            load_factor: lambda,
            iterations,
            residual_norm: last_norm,
            state: state.clone(),
        });
    }
    Ok(out)
}

/// Cylindrical arc length (Crisfield): at most `options.steps` steps, stopping once λ ≥ `lambda_max`.
/// The arc `Δl` is measured on the translational free DOFs; the first step's arc is the one of a
/// load increment `1/options.steps` along the initial tangent, and later arcs adapt to the iteration
/// count (target 5). A step without a real root of the constraint, or without convergence, is retried
/// with half the arc (up to `max_bisections` times).
pub fn solve_static_arc_length(
    system: &mut NonlinearSystem,
    loads: &LoadCase,
    options: &StaticOptions,
    lambda_max: f64,
) -> Result<Vec<StaticStep>> {
    options.validate()?;
    loads.validate(system.model())?;
    let translational: Vec<bool> = system
        .assembler
        .free_dofs()
        .iter()
        .map(|g| g % 6 < 3)
        .collect();
    let tnorm2 = |a: &[f64], b: &[f64]| -> f64 {
        a.iter()
            .zip(b)
            .zip(&translational)
            .filter(|(_, &t)| t)
            .map(|((x, y), _)| x * y)
            .sum()
    };
    let mut state = NodalState::undeformed(system.model().n_nodes());
    let mut lambda = 0.0;
    let mut out = Vec::new();
    let mut arc: Option<f64> = None;
    let mut previous: Option<(Vec<f64>, f64)> = None; // last converged (Δu, Δλ)
    let desired_iterations = 5.0;
    for step in 1..=options.steps {
        let mut bisections = 0;
        let mut total_iterations = 0;
        loop {
            // Predictor: tangent solution for the reference load.
            system.factorise_tangent(&state, Some((loads, lambda)), &[])?;
            let mut ut = system
                .assembler
                .to_free(&loads.force(system.model(), &state)?);
            system.solve_in_place(&mut ut)?;
            let ut2 = tnorm2(&ut, &ut).max(1e-300);
            let dl = *arc.get_or_insert_with(|| ut2.sqrt() / options.steps as f64);
            // Follow the path: the predictor keeps the direction of the last converged increment.
            let sign = match &previous {
                Some((du, _)) if tnorm2(du, &ut) < 0.0 => -1.0,
                _ => 1.0,
            };
            let mut dlam = sign * dl / ut2.sqrt();
            let mut du: Vec<f64> = ut.iter().map(|v| v * dlam).collect();
            let mut trial = state.clone();
            system.apply_free_increment(&mut trial, &du, 1.0);
            let mut converged_at = None;
            let mut iterations = 0;
            let mut last_rn = f64::NAN;
            for it in 1..=options.max_iterations {
                iterations = it;
                let lam = lambda + dlam;
                let (r, reference) = match residual(system, &trial, loads, lam) {
                    Ok(v) => v,
                    Err(_) => break,
                };
                let rn = norm(&r);
                last_rn = rn;
                if !rn.is_finite() {
                    break;
                }
                if converged(system, &trial, rn, reference, options.tolerance) {
                    converged_at = Some(rn);
                    break;
                }
                if system
                    .factorise_tangent(&trial, Some((loads, lam)), &[])
                    .is_err()
                {
                    break;
                }
                let mut ur: Vec<f64> = r.iter().map(|v| -v).collect();
                let mut ut = system
                    .assembler
                    .to_free(&loads.force(system.model(), &trial)?);
                if system.solve_in_place(&mut ur).is_err()
                    || system.solve_in_place(&mut ut).is_err()
                {
                    break;
                }
                // ‖Δu + δu_r + δλ δu_t‖² = Δl² on the translations.
                let w: Vec<f64> = du.iter().zip(&ur).map(|(a, b)| a + b).collect();
                let a = tnorm2(&ut, &ut);
                let b = 2.0 * tnorm2(&ut, &w);
                let c = tnorm2(&w, &w) - dl * dl;
                let disc = b * b - 4.0 * a * c;
                if disc.is_nan() || disc < 0.0 || a <= 0.0 {
                    break;
                }
                let sq = disc.sqrt();
                let roots = [(-b + sq) / (2.0 * a), (-b - sq) / (2.0 * a)];
                // The root whose new increment makes the smaller angle with the current one.
                let score = |g: f64| tnorm2(&du, &w) + g * tnorm2(&du, &ut);
                let g = if score(roots[0]) >= score(roots[1]) {
                    roots[0]
                } else {
                    roots[1]
                };
                let delta: Vec<f64> = ur.iter().zip(&ut).map(|(r, t)| r + g * t).collect();
                system.apply_free_increment(&mut trial, &delta, 1.0);
                for (d, x) in du.iter_mut().zip(&delta) {
                    *d += x;
                }
                dlam += g;
            }
            total_iterations += iterations;
            match converged_at {
                Some(rn) => {
                    lambda += dlam;
                    state = trial;
                    out.push(StaticStep {
                        load_factor: lambda,
                        iterations: total_iterations,
                        residual_norm: rn,
                        state: state.clone(),
                    });
                    previous = Some((du, dlam));
                    let factor = (desired_iterations / (iterations.max(1) as f64))
                        .sqrt()
                        .clamp(0.5, 2.0);
                    arc = Some(dl * factor);
                    break;
                }
                None => {
                    if bisections >= options.max_bisections {
                        return Err(CoroError::NotConverged {
                            step,
                            iteration: iterations,
                            residual_norm: last_rn,
                        });
                    }
                    bisections += 1;
                    arc = Some(dl * 0.5);
                }
            }
        }
        if lambda >= lambda_max {
            break;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::clamp_nodes;
    use crate::{Mesh, ShellSection};

    #[test]
    fn assembled_tangent_matches_finite_differences_of_the_internal_force() {
        let mesh = Mesh::rectangle(12.0, 1.0, 4, 1).unwrap();
        let section = ShellSection::new(1.2e6, 0.0, 1.0, 0.1).unwrap();
        let model = Arc::new(CorotationalModel::new(mesh, section, 1e-3).unwrap());
        let n = model.n_nodes();
        let mut sys = NonlinearSystem::new(model.clone(), &clamp_nodes(n, &[0, 5])).unwrap();
        let mut state = NodalState::undeformed(n);
        let mut d = vec![0.0; 6 * n];
        for i in 0..n {
            let x = model.mesh().nodes()[i][0];
            d[6 * i + 2] = 0.02 * x * x;
            d[6 * i] = -0.001 * x * x;
            d[6 * i + 4] = -0.04 * x;
        }
        let dfree = sys.assembler().to_free(&d);
        sys.apply_free_increment(&mut state, &dfree, 1.0);
        sys.factorise_tangent(&state, None, &[]).unwrap();
        let k = sys.matrix().to_dense();
        let nf = sys.assembler().n_free();
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        let mut kmax: f64 = 0.0;
        for j in 0..nf {
            let mut e = vec![0.0; nf];
            e[j] = h;
            let mut sp = state.clone();
            sys.apply_free_increment(&mut sp, &e, 1.0);
            let mut sm = state.clone();
            sys.apply_free_increment(&mut sm, &e, -1.0);
            let fp = sys.internal_force_free(&sp).unwrap().0;
            let fm = sys.internal_force_free(&sm).unwrap().0;
            for i in 0..nf {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                worst = worst.max((fd - k[(i, j)]).abs());
                kmax = kmax.max(k[(i, j)].abs());
            }
        }
        assert!(worst < 1e-6 * kmax, "worst {worst:e} of {kmax:e}");
        // The LU solves the (non-symmetric) system itself, not its transpose.
        let b: Vec<f64> = (0..nf).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut x = b.clone();
        sys.solve_in_place(&mut x).unwrap();
        let mut res: f64 = 0.0;
        for i in 0..nf {
            let ax: f64 = (0..nf).map(|j| k[(i, j)] * x[j]).sum();
            res = res.max((ax - b[i]).abs());
        }
        let asym = (0..nf)
            .flat_map(|i| (0..nf).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max((k[(i, j)] - k[(j, i)]).abs()));
        assert!(res < 1e-9, "LU residual {res:e} (asymmetry {asym:e})");
    }

    /// The bench system on a 16 × 16 plate (clamped edge, bent large-rotation state): the
    /// nested-dissection LU, its tree split into parallel tasks at every branch, solves it to
    /// round-off and agrees with faer's pivoting LU.
    #[test]
    fn nested_dissection_lu_matches_the_pivoting_lu_on_a_bent_plate() {
        let (model, fixed) = crate::problems::clamped_square_plate(16).unwrap();
        let mut sys = NonlinearSystem::new(model.clone(), &fixed).unwrap();
        let state = crate::problems::bent_state(&model);
        sys.factorise_tangent(&state, None, &[]).unwrap();
        assert!(!sys.use_pivoted);
        let a = sys.matrix().clone();
        let nf = a.nrows();
        let node_of: Vec<usize> = sys.assembler().free_dofs().iter().map(|g| g / 6).collect();
        let mut lu =
            StructuredLu::analyse_nodal(a.symbolic(), &node_of, model.mesh().nodes()).unwrap();
        assert!(lu.is_postordered());
        let amd = StructuredLu::analyse(a.symbolic()).unwrap();
        assert!(lu.factor_flops() <= amd.factor_flops());
        lu.split_everything();
        lu.factorise(a.as_ref()).unwrap();
        let b: Vec<f64> = (0..nf).map(|i| (i as f64 * 0.37).sin() * 1e3).collect();
        let mut x = b.clone();
        lu.solve_in_place(&mut x).unwrap();
        let mut ax = vec![0.0; nf];
        let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
        for c in 0..nf {
            for k in cp[c]..cp[c + 1] {
                ax[ri[k]] += v[k] * x[c];
            }
        }
        let res = norm(&ax.iter().zip(&b).map(|(p, q)| p - q).collect::<Vec<_>>());
        assert!(res <= 1e-10 * norm(&b), "residual {res:e}");
        let mut pivoting = SparseLu::analyse(a.symbolic(), "test").unwrap();
        pivoting.factorise(a.as_ref()).unwrap();
        let mut y = b.clone();
        pivoting.solve_in_place(&mut y).unwrap();
        let diff = norm(&x.iter().zip(&y).map(|(p, q)| p - q).collect::<Vec<_>>());
        assert!(
            diff <= 1e-9 * norm(&y),
            "difference {diff:e} of {:e}",
            norm(&y)
        );
        // the system's own solve gives the same answer
        let mut z = b.clone();
        sys.solve_in_place(&mut z).unwrap();
        let diff = norm(&x.iter().zip(&z).map(|(p, q)| p - q).collect::<Vec<_>>());
        assert!(diff <= 1e-12 * norm(&y), "system solve differs by {diff:e}");
    }

    /// The refill skips the pattern comparison only for the assembler that built the matrix: a
    /// different one swapped in is still caught.
    #[test]
    fn a_swapped_assembler_with_another_pattern_is_refused() {
        let mesh = Mesh::rectangle(1.0, 1.0, 3, 2).unwrap();
        let section = ShellSection::new(1.2e6, 0.3, 1.0, 0.1).unwrap();
        let model = Arc::new(CorotationalModel::new(mesh.clone(), section, 1e-3).unwrap());
        let n = model.n_nodes();
        let mut sys = NonlinearSystem::new(model.clone(), &clamp_nodes(n, &[0, 4])).unwrap();
        let state = NodalState::undeformed(n);
        sys.factorise_tangent(&state, None, &[]).unwrap();
        // a clone (same pattern) is fine
        *sys.assembler_mut() = sys.assembler().clone();
        sys.factorise_tangent(&state, None, &[]).unwrap();
        *sys.assembler_mut() = Assembler::new(&mesh, &clamp_nodes(n, &[0, 1])).unwrap();
        assert!(matches!(
            sys.factorise_tangent(&state, None, &[]),
            Err(CoroError::Invalid { .. })
        ));
    }
}
