//! Modal analysis: the lowest eigenpairs of K x = ω² M x on the free DOFs, modes mass-normalised
//! (xᵢᵀ M xⱼ = δᵢⱼ).
//!
//! Two methods (chosen by [`ModalMethod::Auto`] from the size, [`DENSE_MAX_DOFS`]):
//! - **Dense reduction** for small models: a Cholesky factor turns the pencil into a symmetric
//!   eigenproblem (faer `self_adjoint_eigen`); O(n³), all eigenpairs. It reduces the inverted pencil
//!   (K − σM = L Lᵀ, C = L⁻¹ M L⁻ᵀ, λ = σ + 1/μ) for accuracy of the lowest modes, and falls back to the
//!   classical M = L Lᵀ, C = L⁻¹ K L⁻ᵀ, x = L⁻ᵀ y when K − σM is singular; see [`dense_modes`].
//! - **Shift-invert Lanczos** for large ones: the operator A = (K − σM)⁻¹ M is self-adjoint in the M inner
//!   product, its largest eigenvalues θ = 1/(λ − σ) are the λ nearest above σ. A Lanczos recurrence in the
//!   M inner product (Ericsson & Ruhe 1980; Bathe, *Finite Element Procedures* §11.5) with *full*
//!   M-reorthogonalisation (twice, Gram–Schmidt) over a sparse Cholesky factorisation of K − σM (symbolic
//!   analysis shared with K's pattern) gives the tridiagonal T whose Ritz pairs approximate them; a Ritz
//!   pair is accepted when its residual bound |βₘ sₘᵢ| ≤ tol·|θᵢ|. Single-vector Lanczos finds only one
//!   vector per eigenspace in exact arithmetic, so after convergence the search is *restarted* from a
//!   random vector M-orthogonal to every accepted mode, until a restart finds nothing new below the
//!   n-th eigenvalue (this recovers repeated eigenvalues, e.g. of symmetric plates).

use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::sparse::SparseColMat;
use faer::{Mat, Par, Side};

use super::dot;
use super::linear::SparseCholesky;
use crate::error::{CoroError, Result};

/// Above this many free DOFs [`ModalMethod::Auto`] uses shift-invert Lanczos. Measured here (2-core
/// Sapphire Rapids, 6 modes of a 16 × 16 cantilever, 1632 free DOFs): dense 1.8 s, Lanczos 0.06 s with
/// the same eigenvalues; below ≈ 1000 DOFs the dense O(n³) cost is under ≈ 0.4 s and it needs no
/// convergence test.
pub const DENSE_MAX_DOFS: usize = 1000;

/// Which eigensolver to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModalMethod {
    /// Dense reduction up to [`DENSE_MAX_DOFS`] free DOFs, shift-invert Lanczos above.
    #[default]
    Auto,
    /// Dense reduction (every eigenpair is computed; the lowest are returned).
    Dense,
    /// Shift-invert Lanczos with full M-reorthogonalisation.
    Lanczos,
}

/// Options of [`modal_analysis`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalOptions {
    /// Eigensolver.
    pub method: ModalMethod,
    /// Lanczos shift σ (rad²/s²): modes are sought above it. 0 for a supported structure; a negative
    /// value for a free-floating one (K singular).
    pub shift: f64,
    /// Lanczos acceptance tolerance on the relative residual bound.
    pub tolerance: f64,
}

impl Default for ModalOptions {
    fn default() -> Self {
        Self {
            method: ModalMethod::Auto,
            shift: 0.0,
            tolerance: 1e-10,
        }
    }
}

/// Eigenpairs of K x = ω² M x, lowest first.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// ω² (rad²/s²), ascending.
    pub eigenvalues: Vec<f64>,
    /// Mass-normalised mode shapes on the free DOFs, one vector per mode.
    pub shapes: Vec<Vec<f64>>,
}

impl Modes {
    /// Number of modes.
    pub fn len(&self) -> usize {
        self.eigenvalues.len()
    }
    /// Whether there are no modes.
    pub fn is_empty(&self) -> bool {
        self.eigenvalues.is_empty()
    }
    /// Natural frequencies f = ω / 2π (Hz); a (round-off) negative ω² gives a negative frequency.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.eigenvalues
            .iter()
            .map(|&l| l.signum() * l.abs().sqrt() / (2.0 * std::f64::consts::PI))
            .collect()
    }
}

/// The `n_modes` lowest eigenpairs of K x = ω² M x (free × free `stiffness` and `mass` of one assembler,
/// same pattern), mass-normalised.
pub fn modal_analysis(
    stiffness: &SparseColMat<usize, f64>,
    mass: &SparseColMat<usize, f64>,
    n_modes: usize,
    options: &ModalOptions,
) -> Result<Modes> {
    let n = stiffness.nrows();
    if stiffness.ncols() != n || mass.nrows() != n || mass.ncols() != n {
        return Err(CoroError::Shape {
            what: "mass matrix",
            expected: n,
            got: mass.nrows(),
        });
    }
    if n_modes == 0 || n_modes > n {
        return Err(CoroError::Value {
            name: "n_modes",
            value: n_modes as f64,
            reason: format!("must lie in 1..={n} (the number of free DOFs)"),
        });
    }
    if !options.shift.is_finite() {
        return Err(CoroError::Value {
            name: "shift",
            value: options.shift,
            reason: "must be finite".into(),
        });
    }
    if !(options.tolerance > 0.0 && options.tolerance < 1.0) {
        return Err(CoroError::Value {
            name: "tolerance",
            value: options.tolerance,
            reason: "must lie in (0, 1)".into(),
        });
    }
    let dense = match options.method {
        ModalMethod::Auto => n <= DENSE_MAX_DOFS,
        ModalMethod::Dense => true,
        ModalMethod::Lanczos => false,
    };
    if dense {
        dense_modes(stiffness, mass, n_modes, options.shift)
    } else {
        lanczos_modes(stiffness, mass, n_modes, options)
    }
}

/// Dense reduction. The lowest modes are computed accurately from the *inverted* pencil: with
/// A = K − σM = L Lᵀ, C = L⁻¹ M L⁻ᵀ, C y = μ y gives λ = σ + 1/μ (the largest μ are the lowest λ, found to
/// a relative accuracy set by μ_max, not by the highest frequency — the tiny rotary inertia ρh³/12 makes
/// λ_max/λ₁ ≈ 1e10 and spoils M = L Lᵀ reduction by ≈ 1e-7 on the first mode), x = L⁻ᵀ y/√μ. If K − σM is
/// not positive definite (a free-floating model at σ = 0), the classical reduction M = L Lᵀ,
/// C = L⁻¹ K L⁻ᵀ, x = L⁻ᵀ y is used instead.
pub fn dense_modes(
    stiffness: &SparseColMat<usize, f64>,
    mass: &SparseColMat<usize, f64>,
    n_modes: usize,
    shift: f64,
) -> Result<Modes> {
    let n = stiffness.nrows();
    let k = stiffness.to_dense();
    let m = mass.to_dense();
    let par = if n > 800 { Par::rayon(0) } else { Par::Seq };
    let shifted = Mat::from_fn(n, n, |i, j| k[(i, j)] - shift * m[(i, j)]);
    // reduce B with A = L Lᵀ: C = L⁻¹ B L⁻ᵀ (B symmetric: X = L⁻¹ B, C = L⁻¹ Xᵀ)
    let reduce = |l: faer::MatRef<'_, f64>, b: Mat<f64>| {
        let mut x = b;
        solve_lower_triangular_in_place(l, x.as_mut(), par);
        let mut c = x.transpose().to_owned();
        solve_lower_triangular_in_place(l, c.as_mut(), par);
        Mat::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]))
    };
    let eig = |c: &Mat<f64>| {
        c.self_adjoint_eigen(Side::Lower)
            .map_err(|e| CoroError::Eigen(format!("dense symmetric eigen-solver failed: {e:?}")))
    };
    if let Ok(llt) = shifted.llt(Side::Lower) {
        let l = llt.L();
        let evd = eig(&reduce(l, m))?;
        let mu = evd.S().column_vector();
        let u = evd.U();
        let mut order: Vec<usize> = (0..n).filter(|&i| mu[i] > 0.0).collect();
        order.sort_by(|&a, &b| mu[b].total_cmp(&mu[a]));
        if order.len() < n_modes {
            return Err(CoroError::Eigen(format!(
                "only {} finite modes",
                order.len()
            )));
        }
        let mut y = Mat::<f64>::zeros(n, n_modes);
        for (col, &i) in order.iter().take(n_modes).enumerate() {
            let scale = 1.0 / mu[i].sqrt();
            for r in 0..n {
                y[(r, col)] = u[(r, i)] * scale;
            }
        }
        solve_upper_triangular_in_place(l.transpose(), y.as_mut(), par);
        let eigenvalues = order
            .iter()
            .take(n_modes)
            .map(|&i| shift + 1.0 / mu[i])
            .collect();
        let shapes = (0..n_modes)
            .map(|c| (0..n).map(|i| y[(i, c)]).collect())
            .collect();
        return Ok(Modes {
            eigenvalues,
            shapes,
        });
    }
    let llt = m.llt(Side::Lower).map_err(|e| CoroError::Factorisation {
        what: "mass",
        reason: format!("{e:?}: the mass matrix is not positive definite (a massless DOF?)"),
    })?;
    let l = llt.L();
    let evd = eig(&reduce(l, k))?;
    let s = evd.S().column_vector();
    let u = evd.U();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| s[a].total_cmp(&s[b]));
    let mut y = Mat::<f64>::zeros(n, n_modes);
    for (col, &i) in order.iter().take(n_modes).enumerate() {
        y.col_mut(col).copy_from(u.col(i));
    }
    solve_upper_triangular_in_place(l.transpose(), y.as_mut(), par);
    let eigenvalues = order.iter().take(n_modes).map(|&i| s[i]).collect();
    let shapes = (0..n_modes)
        .map(|c| (0..n).map(|i| y[(i, c)]).collect())
        .collect();
    Ok(Modes {
        eigenvalues,
        shapes,
    })
}

/// y = A x for a CSC matrix (general pattern).
fn matvec(a: &SparseColMat<usize, f64>, x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    let (col_ptr, row_idx, val) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    for j in 0..a.ncols() {
        let xj = x[j];
        if xj != 0.0 {
            for p in col_ptr[j]..col_ptr[j + 1] {
                y[row_idx[p]] += val[p] * xj;
            }
        }
    }
}

/// Deterministic pseudo-random start vector (xorshift64*), reproducible from run to run.
fn start_vector(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            let r = s.wrapping_mul(0x2545_F491_4F6C_DD1D);
            (r >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

struct ShiftInvert<'a> {
    factor: SparseCholesky,
    mass: &'a SparseColMat<usize, f64>,
    shift: f64,
}

/// Accepted eigenpair: λ, x, M x.
struct Pair {
    lambda: f64,
    x: Vec<f64>,
    mx: Vec<f64>,
}

/// M-orthogonalise `w` against the vectors `q` (with `mq` = M q), twice (classical Gram–Schmidt, repeated
/// for full orthogonality in floating point).
fn m_orthogonalise(w: &mut [f64], q: &[Vec<f64>], mq: &[Vec<f64>]) {
    for _ in 0..2 {
        for (qi, mqi) in q.iter().zip(mq) {
            let c = dot(mqi, w);
            for (wk, qk) in w.iter_mut().zip(qi) {
                *wk -= c * qk;
            }
        }
    }
}

/// One Lanczos run from a random vector M-orthogonal to `locked`; returns the accepted Ritz pairs (up to
/// `n_want`, λ ascending above σ).
fn lanczos_run(
    op: &ShiftInvert<'_>,
    locked: &[Pair],
    n_want: usize,
    tol: f64,
    seed: u64,
    below: Option<f64>,
) -> Result<Vec<Pair>> {
    let n = op.mass.nrows();
    let room = n.saturating_sub(locked.len());
    if room == 0 {
        return Ok(Vec::new());
    }
    let max_steps = room.min(10 * n_want + 100);
    let locked_x: Vec<Vec<f64>> = locked.iter().map(|p| p.x.clone()).collect();
    let locked_mx: Vec<Vec<f64>> = locked.iter().map(|p| p.mx.clone()).collect();

    let mut q: Vec<Vec<f64>> = Vec::new();
    let mut mq: Vec<Vec<f64>> = Vec::new();
    let mut alpha: Vec<f64> = Vec::new();
    let mut beta: Vec<f64> = Vec::new(); // beta[j] couples q_j and q_{j+1}

    let mut r = start_vector(n, seed);
    m_orthogonalise(&mut r, &locked_x, &locked_mx);
    let mut mr = vec![0.0; n];
    matvec(op.mass, &r, &mut mr);
    let b0 = dot(&r, &mr).sqrt();
    if b0.is_nan() || b0 <= 0.0 {
        return Err(CoroError::Eigen(
            "Lanczos start vector has zero M-norm".into(),
        ));
    }
    q.push(r.iter().map(|v| v / b0).collect());
    mq.push(mr.iter().map(|v| v / b0).collect());

    let check_every = 5usize;
    let mut next_check = 0usize;
    loop {
        let j = q.len() - 1;
        // w = (K − σM)⁻¹ M q_j
        let mut w = mq[j].clone();
        op.factor.solve_in_place(&mut w)?;
        let a = dot(&mq[j], &w);
        alpha.push(a);
        for (wk, qk) in w.iter_mut().zip(&q[j]) {
            *wk -= a * qk;
        }
        if j > 0 {
            let b = beta[j - 1];
            for (wk, qk) in w.iter_mut().zip(&q[j - 1]) {
                *wk -= b * qk;
            }
        }
        m_orthogonalise(&mut w, &locked_x, &locked_mx);
        m_orthogonalise(&mut w, &q, &mq);
        let mut mw = vec![0.0; n];
        matvec(op.mass, &w, &mut mw);
        let b = dot(&w, &mw).max(0.0).sqrt();
        let steps = q.len();
        let scale = alpha.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let exhausted = b.is_nan() || b <= 1e-14 * scale || steps >= max_steps;
        // test for convergence every `check_every` steps once there are enough Ritz pairs
        let due = steps >= n_want.min(room) && steps >= next_check;
        if due {
            next_check = steps + check_every;
        }
        if exhausted || due {
            // Ritz pairs of T
            let t = Mat::from_fn(steps, steps, |r, c| {
                if r == c {
                    alpha[r]
                } else if r == c + 1 {
                    beta[c]
                } else if c == r + 1 {
                    beta[r]
                } else {
                    0.0
                }
            });
            let evd = t
                .self_adjoint_eigen(Side::Lower)
                .map_err(|e| CoroError::Eigen(format!("tridiagonal eigen-solver failed: {e:?}")))?;
            let theta = evd.S().column_vector();
            let s = evd.U();
            // largest θ first (λ nearest above σ)
            let mut order: Vec<usize> = (0..steps).filter(|&i| theta[i] > 0.0).collect();
            order.sort_by(|&x, &y| theta[y].total_cmp(&theta[x]));
            let converged = |i: usize| (b * s[(steps - 1, i)]).abs() <= tol * theta[i].abs();
            let (wanted, all_converged) = match below {
                // a check run: the Ritz values below `limit`, and the first one above it (which
                // certifies that nothing else lies below), must have converged
                Some(limit) => {
                    let lambda = |i: usize| op.shift + 1.0 / theta[i];
                    let under = order
                        .iter()
                        .take_while(|&&i| lambda(i) < limit)
                        .count()
                        .min(n_want);
                    let certify = (under + 1).min(order.len());
                    (
                        under,
                        certify > 0 && order[..certify].iter().all(|&i| converged(i)),
                    )
                }
                None => {
                    let wanted = order.len().min(n_want);
                    (
                        wanted,
                        wanted == n_want.min(room) && order[..wanted].iter().all(|&i| converged(i)),
                    )
                }
            };
            if all_converged || exhausted {
                let mut out = Vec::new();
                for &i in &order[..wanted] {
                    if !(converged(i) || b <= 1e-14 * scale) {
                        continue;
                    }
                    let mut x = vec![0.0; n];
                    for (k, qk) in q.iter().enumerate() {
                        let c = s[(k, i)];
                        for (xv, qv) in x.iter_mut().zip(qk) {
                            *xv += c * qv;
                        }
                    }
                    let mut mx = vec![0.0; n];
                    matvec(op.mass, &x, &mut mx);
                    let nrm = dot(&x, &mx).sqrt();
                    x.iter_mut().for_each(|v| *v /= nrm);
                    mx.iter_mut().for_each(|v| *v /= nrm);
                    out.push(Pair {
                        lambda: op.shift + 1.0 / theta[i],
                        x,
                        mx,
                    });
                }
                if out.is_empty() && !all_converged && below.is_none() {
                    return Err(CoroError::Eigen(format!(
                        "shift-invert Lanczos did not converge in {steps} steps (tolerance {tol:e})"
                    )));
                }
                return Ok(out);
            }
        }
        beta.push(b);
        q.push(w.iter().map(|v| v / b).collect());
        mq.push(mw.iter().map(|v| v / b).collect());
    }
}

/// Shift-invert Lanczos with full M-reorthogonalisation and restarts for repeated eigenvalues.
pub fn lanczos_modes(
    stiffness: &SparseColMat<usize, f64>,
    mass: &SparseColMat<usize, f64>,
    n_modes: usize,
    options: &ModalOptions,
) -> Result<Modes> {
    if stiffness.symbolic().col_ptr() != mass.symbolic().col_ptr()
        || stiffness.symbolic().row_idx() != mass.symbolic().row_idx()
    {
        return Err(CoroError::Invalid {
            name: "mass",
            reason: "stiffness and mass must share one pattern (one assembler)".into(),
        });
    }
    let sigma = options.shift;
    let mut shifted = stiffness.clone();
    for (kv, mv) in shifted.val_mut().iter_mut().zip(mass.val()) {
        *kv -= sigma * mv;
    }
    let mut factor = SparseCholesky::analyse(shifted.symbolic(), "K - shift * M")?;
    factor.factorise(shifted.as_ref()).map_err(|e| match e {
        CoroError::Factorisation { what, reason } => CoroError::Factorisation {
            what,
            reason: format!(
                "{reason}; at shift {sigma:e} the stiffness is singular (free-floating model?): use a negative shift"
            ),
        },
        other => other,
    })?;
    let op = ShiftInvert {
        factor,
        mass,
        shift: sigma,
    };

    let mut found = lanczos_run(&op, &[], n_modes, options.tolerance, 1, None)?;
    found.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
    found.truncate(n_modes);
    // restarts M-orthogonal to the accepted modes: recover missing copies of repeated eigenvalues
    for round in 0..n_modes {
        if found.len() >= mass.nrows() {
            break;
        }
        let limit = found.last().map(|p| p.lambda).unwrap_or(f64::INFINITY);
        let fresh = lanczos_run(
            &op,
            &found,
            n_modes,
            options.tolerance,
            2 + round as u64,
            (found.len() >= n_modes).then_some(limit),
        )?;
        let before = found.len();
        let full = found.len() >= n_modes;
        for p in fresh {
            if !full || p.lambda < limit * (1.0 - 1e-12) + 1e-300 {
                found.push(p);
            }
        }
        found.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
        found.truncate(n_modes);
        let improved =
            found.len() > before || found.last().map(|p| p.lambda).unwrap_or(f64::INFINITY) < limit;
        if !improved && found.len() >= n_modes {
            break;
        }
    }
    if found.len() < n_modes {
        return Err(CoroError::Eigen(format!(
            "shift-invert Lanczos found {} of {n_modes} modes",
            found.len()
        )));
    }
    Ok(Modes {
        eigenvalues: found.iter().map(|p| p.lambda).collect(),
        shapes: found.into_iter().map(|p| p.x).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::{clamp_nodes, Assembler};
    use crate::{Mesh, ShellSection};

    fn cantilever(
        nx: usize,
        ny: usize,
        lumped: bool,
    ) -> (SparseColMat<usize, f64>, SparseColMat<usize, f64>) {
        let mesh = Mesh::rectangle(0.3, 0.2, nx, ny).unwrap();
        let s = ShellSection::new(70e9, 0.3, 2700.0, 0.002).unwrap();
        let clamped: Vec<usize> = (0..=ny).map(|j| j * (nx + 1)).collect();
        let mut asm = Assembler::new(&mesh, &clamp_nodes(mesh.n_nodes(), &clamped)).unwrap();
        let k = asm.linear_stiffness(&mesh, &s, 1e-3).unwrap();
        let m = asm.linear_mass(&mesh, &s, lumped).unwrap();
        (k, m)
    }

    fn check_mass_normalised(m: &SparseColMat<usize, f64>, modes: &Modes) {
        let n = m.nrows();
        let mut mx = vec![0.0; n];
        for i in 0..modes.len() {
            matvec(m, &modes.shapes[i], &mut mx);
            for j in 0..modes.len() {
                let g = dot(&modes.shapes[j], &mx);
                let expect = if i == j { 1.0 } else { 0.0 };
                assert!((g - expect).abs() < 1e-8, "x{j}ᵀ M x{i} = {g}");
            }
        }
    }

    #[test]
    fn dense_and_lanczos_agree() {
        for lumped in [false, true] {
            let (k, m) = cantilever(6, 4, lumped);
            let dense = modal_analysis(
                &k,
                &m,
                8,
                &ModalOptions {
                    method: ModalMethod::Dense,
                    ..Default::default()
                },
            )
            .unwrap();
            let lz = modal_analysis(
                &k,
                &m,
                8,
                &ModalOptions {
                    method: ModalMethod::Lanczos,
                    ..Default::default()
                },
            )
            .unwrap();
            for i in 0..8 {
                let rel = (dense.eigenvalues[i] - lz.eigenvalues[i]).abs() / dense.eigenvalues[i];
                assert!(
                    rel < 1e-9,
                    "mode {i}: {} vs {}",
                    dense.eigenvalues[i],
                    lz.eigenvalues[i]
                );
                // same shape up to sign
                let d = dot(&dense.shapes[i], &lz.shapes[i]);
                let nd = dot(&dense.shapes[i], &dense.shapes[i]);
                assert!(
                    (d.abs() / nd - 1.0).abs() < 1e-6,
                    "mode {i} shapes differ: {}",
                    d / nd
                );
            }
            check_mass_normalised(&m, &dense);
            check_mass_normalised(&m, &lz);
            // K x = λ M x
            let n = k.nrows();
            let (mut kx, mut mx) = (vec![0.0; n], vec![0.0; n]);
            matvec(&k, &lz.shapes[0], &mut kx);
            matvec(&m, &lz.shapes[0], &mut mx);
            let res: f64 = kx
                .iter()
                .zip(&mx)
                .map(|(a, b)| (a - lz.eigenvalues[0] * b).powi(2))
                .sum::<f64>()
                .sqrt();
            let nrm: f64 = kx.iter().map(|a| a * a).sum::<f64>().sqrt();
            assert!(res < 1e-8 * nrm);
        }
    }

    #[test]
    fn lanczos_recovers_repeated_eigenvalues() {
        // a square plate clamped on all four edges: modes (1,2) and (2,1) share one frequency
        let n = 8;
        let mesh = Mesh::rectangle(1.0, 1.0, n, n).unwrap();
        let s = ShellSection::new(1e7, 0.3, 1000.0, 0.01).unwrap();
        let edge: Vec<usize> = (0..mesh.n_nodes())
            .filter(|&i| i % (n + 1) == 0 || i % (n + 1) == n || i <= n || i >= n * (n + 1))
            .collect();
        let mut asm = Assembler::new(&mesh, &clamp_nodes(mesh.n_nodes(), &edge)).unwrap();
        let k = asm.linear_stiffness(&mesh, &s, 1e-3).unwrap();
        let m = asm.linear_mass(&mesh, &s, false).unwrap();
        let dense = modal_analysis(
            &k,
            &m,
            6,
            &ModalOptions {
                method: ModalMethod::Dense,
                ..Default::default()
            },
        )
        .unwrap();
        assert!((dense.eigenvalues[1] / dense.eigenvalues[2] - 1.0).abs() < 1e-9);
        let lz = modal_analysis(
            &k,
            &m,
            6,
            &ModalOptions {
                method: ModalMethod::Lanczos,
                ..Default::default()
            },
        )
        .unwrap();
        for i in 0..6 {
            assert!(
                (dense.eigenvalues[i] / lz.eigenvalues[i] - 1.0).abs() < 1e-9,
                "{:?} vs {:?}",
                dense.eigenvalues,
                lz.eigenvalues
            );
        }
        check_mass_normalised(&m, &lz);
    }

    #[test]
    fn free_floating_plate_has_six_rigid_modes() {
        let mesh = Mesh::rectangle(0.4, 0.3, 4, 3).unwrap();
        let s = ShellSection::new(70e9, 0.3, 2700.0, 0.004).unwrap();
        let mut asm = Assembler::new(&mesh, &vec![false; 6 * mesh.n_nodes()]).unwrap();
        let k = asm.linear_stiffness(&mesh, &s, 1e-3).unwrap();
        let m = asm.linear_mass(&mesh, &s, false).unwrap();
        // dense: K is singular, so the M = L Lᵀ reduction is used
        let dense = modal_analysis(
            &k,
            &m,
            8,
            &ModalOptions {
                method: ModalMethod::Dense,
                ..Default::default()
            },
        )
        .unwrap();
        let scale = dense.eigenvalues[6];
        assert!(
            dense.eigenvalues[..6]
                .iter()
                .all(|l| l.abs() < 1e-6 * scale),
            "{:?}",
            dense.eigenvalues
        );
        // Lanczos at σ = 0 reports the mechanism; a negative shift finds the same spectrum
        let at_zero = modal_analysis(
            &k,
            &m,
            8,
            &ModalOptions {
                method: ModalMethod::Lanczos,
                ..Default::default()
            },
        );
        assert!(matches!(at_zero, Err(CoroError::Factorisation { .. })));
        let shifted = modal_analysis(
            &k,
            &m,
            8,
            &ModalOptions {
                method: ModalMethod::Lanczos,
                shift: -1e-2 * scale,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(
            shifted.eigenvalues[..6]
                .iter()
                .all(|l| l.abs() < 1e-6 * scale),
            "{:?}",
            shifted.eigenvalues
        );
        for i in 6..8 {
            assert!((shifted.eigenvalues[i] / dense.eigenvalues[i] - 1.0).abs() < 1e-8);
        }
    }

    #[test]
    fn rejects_bad_requests() {
        let (k, m) = cantilever(2, 2, false);
        assert!(modal_analysis(&k, &m, 0, &ModalOptions::default()).is_err());
        assert!(modal_analysis(&k, &m, k.nrows() + 1, &ModalOptions::default()).is_err());
    }
}
