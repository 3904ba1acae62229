//! Anderson acceleration of a fixed-point iteration `x ← x + f(x)`.
//!
//! Modified Newton keeps a factorised tangent `K₀` over many steps; its iteration is the fixed-point
//! map `x ↦ x + f(x)` with the correction `f = −K₀⁻¹ g(x)`. It contracts by the spectral radius of
//! `I − K₀⁻¹ K`, and a few directions in which the stale `K₀` is wrong stall it, however good it is
//! elsewhere. Anderson acceleration (type II; Anderson 1965, J. ACM 12(4); Walker & Ni 2011, SIAM J.
//! Numer. Anal. 49(4), eq. 2.2) keeps the last `depth` differences of the iterates and of their
//! corrections, `ΔX = [Δx_i]`, `ΔF = [Δf_i]`, and steps to
//!
//! `x⁺ = x + f − (ΔX + ΔF) γ`,  `γ = argmin ‖f − ΔF γ‖₂`,
//!
//! which removes the stalled directions the history has seen. On a linear residual it produces the
//! iterates of GMRES on `K₀⁻¹ K` (Walker & Ni, Theorem 2.2), at the cost of one residual and one
//! back-substitution per iteration and no new factorisation.

use std::collections::VecDeque;

use super::{dot, norm};

/// The accelerator's history (see the module doc). The least squares for `γ` is solved by a modified
/// Gram–Schmidt QR of `ΔF`; columns that are numerically dependent on the earlier ones are left out.
#[derive(Debug, Clone)]
pub struct Anderson {
    depth: usize,
    dx: VecDeque<Vec<f64>>,
    df: VecDeque<Vec<f64>>,
    last: Option<(Vec<f64>, Vec<f64>)>,
}

/// A column of `ΔF` whose part orthogonal to the earlier ones is below this fraction of its norm is
/// left out of the least squares.
const DEPENDENT: f64 = 1e-10;

impl Anderson {
    /// An empty history that keeps at most `depth` differences (`depth` = 0: plain iteration).
    pub fn new(depth: usize) -> Self {
        Self {
            depth,
            dx: VecDeque::with_capacity(depth + 1),
            df: VecDeque::with_capacity(depth + 1),
            last: None,
        }
    }

    /// Differences stored so far.
    pub fn len(&self) -> usize {
        self.df.len()
    }

    /// Whether no difference is stored yet (the next step is a plain one).
    pub fn is_empty(&self) -> bool {
        self.df.is_empty()
    }

    /// The next iterate from the iterate `x` and its correction `f` (both of the same length as every
    /// earlier pair); the first call returns `x + f`.
    pub fn next(&mut self, x: &[f64], f: &[f64]) -> Vec<f64> {
        if let Some((x0, f0)) = self.last.take() {
            self.dx
                .push_back(x.iter().zip(&x0).map(|(a, b)| a - b).collect());
            self.df
                .push_back(f.iter().zip(&f0).map(|(a, b)| a - b).collect());
            if self.dx.len() > self.depth {
                self.dx.pop_front();
                self.df.pop_front();
            }
        }
        self.last = Some((x.to_vec(), f.to_vec()));
        let mut out: Vec<f64> = x.iter().zip(f).map(|(a, b)| a + b).collect();
        let (kept, gamma) = self.least_squares(f);
        for (&j, g) in kept.iter().zip(&gamma) {
            for ((o, a), b) in out.iter_mut().zip(&self.dx[j]).zip(&self.df[j]) {
                *o -= g * (a + b);
            }
        }
        out
    }

    /// `γ = argmin ‖f − ΔF γ‖` over the independent columns of `ΔF`: their indices and `γ`.
    fn least_squares(&self, f: &[f64]) -> (Vec<usize>, Vec<f64>) {
        let m = self.df.len();
        let mut q: Vec<Vec<f64>> = Vec::with_capacity(m);
        // r[i][c]: row i of R for the kept column c (upper triangular)
        let mut r: Vec<Vec<f64>> = Vec::with_capacity(m);
        let mut kept = Vec::with_capacity(m);
        for (j, column) in self.df.iter().enumerate() {
            let mut v = column.clone();
            let n0 = norm(&v);
            let mut coefficients = Vec::with_capacity(q.len() + 1);
            for qi in &q {
                let c = dot(qi, &v);
                coefficients.push(c);
                for (a, b) in v.iter_mut().zip(qi) {
                    *a -= c * b;
                }
            }
            let nv = norm(&v);
            if nv.is_nan() || nv <= DEPENDENT * n0 {
                continue;
            }
            coefficients.push(nv);
            v.iter_mut().for_each(|a| *a /= nv);
            q.push(v);
            r.push(coefficients);
            kept.push(j);
        }
        // R γ = Qᵀ f by back substitution; column c of R is r[c][..=c]
        let k = kept.len();
        let mut gamma: Vec<f64> = q.iter().map(|qi| dot(qi, f)).collect();
        for i in (0..k).rev() {
            let mut s = gamma[i];
            for c in i + 1..k {
                s -= r[c][i] * gamma[c];
            }
            gamma[i] = s / r[i][i];
        }
        (kept, gamma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `K x = b` with `K = K₀ + c uuᵀ`: the stale `K₀⁻¹` is wrong in one direction only.
    fn problem(n: usize, c: f64) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>) {
        let k0: Vec<f64> = (0..n).map(|i| 2.0 + i as f64).collect();
        let u: Vec<f64> = (0..n).map(|i| ((i * 7 % 5) as f64 - 2.0) / 3.0).collect();
        let k: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| if i == j { k0[i] } else { 0.0 } + c * u[i] * u[j])
                    .collect()
            })
            .collect();
        let b: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64).sin()).collect();
        (k, k0, b)
    }

    fn residual(k: &[Vec<f64>], b: &[f64], x: &[f64]) -> Vec<f64> {
        k.iter().zip(b).map(|(row, bi)| dot(row, x) - bi).collect()
    }

    /// Iterate `x ← x − K₀⁻¹ g(x)`, accelerated or not; the residual norms.
    fn iterate(depth: usize, steps: usize) -> Vec<f64> {
        let (k, k0, b) = problem(12, 6.0);
        let mut x = vec![0.0; 12];
        let mut aa = Anderson::new(depth);
        let mut out = Vec::new();
        for _ in 0..steps {
            let g = residual(&k, &b, &x);
            out.push(norm(&g));
            let f: Vec<f64> = g.iter().zip(&k0).map(|(gi, d)| -gi / d).collect();
            x = aa.next(&x, &f);
        }
        out
    }

    #[test]
    fn a_one_direction_error_of_the_stale_tangent_is_removed_in_two_accelerated_steps() {
        // K₀⁻¹ K has one eigenvalue far from 1 (the rank-one term): plain iteration stalls on it;
        // on a linear problem Anderson is GMRES, which finds a rank-one perturbation of the identity
        // in two iterations. The first step is a plain one, so iterate 3 is exact to round-off.
        let plain = iterate(0, 12);
        let accelerated = iterate(5, 4);
        let ratio = plain[11] / plain[10];
        assert!(ratio > 0.5, "plain iteration should stall: ratio {ratio}");
        assert!(
            accelerated[3] < 1e-12 * accelerated[0],
            "accelerated residuals {accelerated:?}"
        );
    }

    #[test]
    fn the_first_step_is_plain_and_depth_bounds_the_history() {
        let mut aa = Anderson::new(2);
        assert!(aa.is_empty());
        assert_eq!(aa.next(&[1.0, 2.0], &[0.5, -1.0]), vec![1.5, 1.0]);
        for s in 0..5 {
            let x = [1.0 + s as f64, 0.5 * s as f64];
            let f = [0.3 / (s + 1) as f64, -0.2 * s as f64];
            aa.next(&x, &f);
        }
        assert_eq!(aa.len(), 2);
    }

    #[test]
    fn a_repeated_difference_is_left_out_of_the_least_squares() {
        // the same correction twice: ΔF = 0 is dependent and ignored, the step stays plain
        let mut aa = Anderson::new(3);
        aa.next(&[0.0, 0.0], &[1.0, 1.0]);
        let x = aa.next(&[1.0, 1.0], &[1.0, 1.0]);
        assert_eq!(x, vec![2.0, 2.0]);
    }
}
