//! Influence matrix of the bound rings on the collocation points and its dense LU
//! (Katz & Plotkin §12.3 eq. 12.24, §13.12 eq. 13.139).
//!
//! `A[k][l]` is the normal velocity at collocation point k induced by ring l of unit circulation,
//! `(u_kl · n_k)`. It is assembled edge by edge: each of the 2MN + M + N distinct ring edges is
//! evaluated once at each collocation point and added to its two rings' columns with ±1. With
//! `mirror_y0` each edge's image across y = 0 adds to the same columns (symmetric flow of a
//! half-wing at a wall). The steady influence matrix replaces the trailing-edge edges by the
//! steady wake (a ring per trailing-edge column carrying Γ of its trailing-edge panel, running a
//! long way along the free stream: the Kutta condition of K&P §12.3), so the trailing legs become
//! two semi-infinite-like lines and the trailing-edge segment cancels.
//!
//! The matrix depends on the geometry only: [`InfluenceSolver`] holds the factorisation
//! (faer `partial_piv_lu`) and is rebuilt only when the geometry changes.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::{Mat, Par};
use rayon::prelude::*;

use crate::biot_savart::{add, default_path, normal_wash, reflect_y, Core, KernelPath, SegmentSet};
use crate::error::{Result, VlmError};
use crate::lattice::{ring_grid_edges, Lattice, NONE};
use crate::ring_grid::{is_ring_grid, RingGrid};

/// A vortex segment with its end points and the rings whose strengths it carries (± sign).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundEdge {
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub plus: usize,
    pub minus: usize,
}

impl BoundEdge {
    #[inline]
    pub fn strength(&self, gamma: &[f64]) -> f64 {
        let p = if self.plus == NONE {
            0.0
        } else {
            gamma[self.plus]
        };
        let m = if self.minus == NONE {
            0.0
        } else {
            gamma[self.minus]
        };
        p - m
    }
}

/// The bound edges of the lattice in [`ring_grid_edges`] order. With `steady_wake = Some(w)` the
/// trailing-edge spanwise edges are left out and the steady wake's legs `R(M, j) → R(M, j) + w`
/// and far edges are appended (their strengths expressed through the trailing-edge rings).
pub fn bound_edges(lattice: &Lattice, steady_wake: Option<[f64; 3]>) -> Vec<BoundEdge> {
    let (m, n) = (lattice.m(), lattice.n());
    let rp = lattice.ring_points();
    let mut out: Vec<BoundEdge> = ring_grid_edges(m, n)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| steady_wake.is_none() || !(m * n..(m + 1) * n).contains(k))
        .map(|(_, e)| BoundEdge {
            a: rp[e.a],
            b: rp[e.b],
            plus: e.plus,
            minus: e.minus,
        })
        .collect();
    if let Some(w) = steady_wake {
        let te = lattice.trailing_ring_points();
        let ring = |j: usize| (m - 1) * n + j;
        for j in 0..=n {
            out.push(BoundEdge {
                a: te[j],
                b: add(te[j], w),
                plus: if j > 0 { ring(j - 1) } else { NONE },
                minus: if j < n { ring(j) } else { NONE },
            });
        }
        for j in 0..n {
            out.push(BoundEdge {
                a: add(te[j], w),
                b: add(te[j + 1], w),
                plus: NONE,
                minus: ring(j),
            });
        }
    }
    out
}

/// The influence matrix (row-major, `n_panels²`) of `edges` on the lattice's collocation points
/// along their normals, with the kernel regularisation `core` and optional images across y = 0,
/// on the build [`default_path`] chose.
pub fn influence_matrix_rows(
    lattice: &Lattice,
    edges: &[BoundEdge],
    core: Core,
    mirror_y0: bool,
) -> Vec<f64> {
    influence_matrix_rows_with(default_path(), lattice, edges, core, mirror_y0)
}

/// [`influence_matrix_rows`] on the build `path` (tests and benchmarks; the portable one when this
/// CPU lacks it). The lattice's own ring grid ([`bound_edges`] without a steady wake, the matrix
/// a deforming surface needs every step) runs the grid kernels of [`RingGrid`] (shared end
/// distances, segments in the lanes, ring columns summed in place); any other edge list, the
/// edge-by-edge normal wash.
pub fn influence_matrix_rows_with(
    path: KernelPath,
    lattice: &Lattice,
    edges: &[BoundEdge],
    core: Core,
    mirror_y0: bool,
) -> Vec<f64> {
    if is_ring_grid(lattice, edges) {
        return RingGrid::new(lattice, core).influence_rows(
            path,
            lattice.collocation_points(),
            lattice.normals(),
            mirror_y0,
        );
    }
    edge_assembly(path, lattice, edges, core, mirror_y0)
}

/// The influence matrix of any edge list, edge by edge: each edge's normal wash at every
/// collocation point ([`normal_wash`]) added to its two rings' columns with ±1.
pub fn edge_assembly(
    path: KernelPath,
    lattice: &Lattice,
    edges: &[BoundEdge],
    core: Core,
    mirror_y0: bool,
) -> Vec<f64> {
    let np = lattice.n_panels();
    let cp = lattice.collocation_points();
    let nv = lattice.normals();
    // Unit-strength segments in edge order (each edge's image next to it), zero-length edges kept
    // so that column j of the normal wash is edge j / (1 + mirror).
    let per = if mirror_y0 { 2 } else { 1 };
    let mut segs = SegmentSet::with_capacity(per * edges.len());
    for e in edges {
        segs.push_indexed(e.a, e.b, 1.0, core);
        if mirror_y0 {
            segs.push_indexed(reflect_y(e.b), reflect_y(e.a), 1.0, core);
        }
    }
    let ns = segs.len();
    let mut a = vec![0.0; np * np];
    a.par_chunks_mut(BLOCK * np)
        .enumerate()
        .for_each(|(blk, rows)| {
            let k0 = blk * BLOCK;
            let nb = rows.len() / np;
            let mut wash = vec![0.0; nb * ns];
            normal_wash(path, &cp[k0..k0 + nb], &nv[k0..k0 + nb], &segs, &mut wash);
            for (row, w) in rows.chunks_mut(np).zip(wash.chunks(ns)) {
                for (j, e) in edges.iter().enumerate() {
                    let mut v = w[per * j];
                    if mirror_y0 {
                        v += w[per * j + 1];
                    }
                    if e.plus != NONE {
                        row[e.plus] += v;
                    }
                    if e.minus != NONE {
                        row[e.minus] -= v;
                    }
                }
            }
        });
    a
}

/// Collocation points per parallel task of [`influence_matrix_rows`] (a multiple of 8 lanes).
const BLOCK: usize = 16;

/// The influence matrix as a faer matrix.
pub fn influence_matrix(
    lattice: &Lattice,
    edges: &[BoundEdge],
    core: Core,
    mirror_y0: bool,
) -> Mat<f64> {
    let np = lattice.n_panels();
    let rows = influence_matrix_rows(lattice, edges, core, mirror_y0);
    Mat::from_fn(np, np, |i, j| rows[i * np + j])
}

/// `Σ a_i b_i` with eight independent partial sums (vectorises; a single running sum is bound by
/// the add latency).
#[inline]
pub fn dot_slices(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Dense LU of an influence matrix, kept while the geometry is unchanged.
pub struct InfluenceSolver {
    /// L (unit lower, below the diagonal) and U (upper, with the diagonal) of `P A = L U`, row-major.
    factors: Vec<f64>,
    /// Row permutation: row i of `P A` is row `perm[i]` of `A`.
    perm: Vec<usize>,
    n: usize,
}

impl std::fmt::Debug for InfluenceSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "InfluenceSolver {{ n: {} }}", self.n)
    }
}

impl InfluenceSolver {
    /// Factorise `a` (partial pivoting). A zero or relatively tiny pivot (|u_ii| < 1e-13 max|u|) is
    /// a [`VlmError::Singular`]: two coincident collocation points, a ring folded onto another.
    pub fn new(a: &Mat<f64>) -> Result<Self> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(VlmError::Shape {
                what: "influence matrix columns",
                expected: n,
                got: a.ncols(),
            });
        }
        if (0..n).any(|j| (0..n).any(|i| !a[(i, j)].is_finite())) {
            return Err(VlmError::NonFinite("influence matrix"));
        }
        // In-place LU, sequential: at a few hundred unknowns faer's parallel split costs more than it
        // saves on this 2-core class of machine (measured: 13 × 30 panels, 8 ms vs see benches).
        let mut lu = a.to_owned();
        let mut perm = vec![0usize; n];
        let mut perm_inv = vec![0usize; n];
        let par = Par::Seq;
        let mut buf = MemBuffer::new(lu_in_place_scratch::<usize, f64>(
            n,
            n,
            par,
            Default::default(),
        ));
        lu_in_place(
            lu.as_mut(),
            &mut perm,
            &mut perm_inv,
            par,
            MemStack::new(&mut buf),
            Default::default(),
        );
        let mut umax = 0.0f64;
        let mut umin = f64::INFINITY;
        for i in 0..n {
            let d = lu[(i, i)].abs();
            if !d.is_finite() {
                // faer leaves 0/0 on the diagonal of an exactly singular matrix.
                return Err(VlmError::Singular(format!("non-finite pivot at row {i}")));
            }
            umax = umax.max(d);
            umin = umin.min(d);
        }
        if n > 0 && umin <= 1e-13 * umax {
            return Err(VlmError::Singular(format!(
                "smallest pivot {umin:.3e}, largest {umax:.3e}"
            )));
        }
        let mut factors = vec![0.0; n * n];
        for j in 0..n {
            let col = lu.col(j);
            for i in 0..n {
                factors[i * n + j] = col[i];
            }
        }
        Ok(Self { factors, perm, n })
    }

    pub fn size(&self) -> usize {
        self.n
    }

    /// Solve `A x = rhs` in place.
    pub fn solve_in_place(&self, rhs: &mut [f64]) -> Result<()> {
        if rhs.len() != self.n {
            return Err(VlmError::Shape {
                what: "right-hand side",
                expected: self.n,
                got: rhs.len(),
            });
        }
        // Permute, then forward (unit L) and back (U) substitution on the row-major factors: a
        // single right-hand side of a few hundred unknowns, cheaper sequential than dispatched.
        // Both sweeps take their row sums with the eight accumulators of `dot_slices`: a plain
        // iterator sum is one chain of dependent adds (latency-bound, no SIMD).
        let n = self.n;
        let mut y: Vec<f64> = self.perm.iter().map(|&p| rhs[p]).collect();
        for i in 0..n {
            let s = dot_slices(&self.factors[i * n..i * n + i], &y[..i]);
            y[i] -= s;
        }
        for i in (0..n).rev() {
            let row = &self.factors[i * n..(i + 1) * n];
            let s = dot_slices(&row[i + 1..], &y[i + 1..]);
            y[i] = (y[i] - s) / row[i];
        }
        rhs.copy_from_slice(&y);
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(VlmError::NonFinite("ring circulations"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::biot_savart::{dot, segment_velocity};

    fn flat(m: usize, n: usize, c: f64, b: f64) -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for i in 0..=m {
            for j in 0..=n {
                v.push([
                    c * i as f64 / m as f64,
                    b * (j as f64 / n as f64 - 0.5),
                    0.0,
                ]);
            }
        }
        v
    }

    /// Edge-once assembly equals the sum over each ring's four sides evaluated separately.
    #[test]
    fn edge_assembly_equals_ring_by_ring_sum() {
        let (m, n) = (3, 4);
        let lat = Lattice::new(m, n, &flat(m, n, 1.0, 3.0)).unwrap();
        let a = influence_matrix(
            &lat,
            &bound_edges(&lat, None),
            Core::CutOff { radius: 1e-10 },
            false,
        );
        let rp = lat.ring_points();
        let core = Core::CutOff { radius: 1e-10 };
        for k in 0..m * n {
            for i in 0..m {
                for j in 0..n {
                    let w = n + 1;
                    let c = [
                        rp[i * w + j],
                        rp[i * w + j + 1],
                        rp[(i + 1) * w + j + 1],
                        rp[(i + 1) * w + j],
                    ];
                    let mut u = [0.0; 3];
                    for s in 0..4 {
                        u = add(
                            u,
                            segment_velocity(
                                lat.collocation_points()[k],
                                c[s],
                                c[(s + 1) % 4],
                                core,
                            ),
                        );
                    }
                    let ref_val = dot(u, lat.normals()[k]);
                    assert!((a[(k, i * n + j)] - ref_val).abs() < 1e-13 * ref_val.abs().max(1e-3));
                }
            }
        }
        // A ring induces downwash (negative normal velocity) at its own collocation point.
        for k in 0..m * n {
            assert!(a[(k, k)] < 0.0);
        }
    }

    /// Mirror symmetry: a half wing with its image equals the full wing (symmetric load).
    #[test]
    fn mirrored_half_wing_equals_full_wing() {
        let (m, n) = (2, 6);
        let full = Lattice::new(m, n, &flat(m, n, 1.0, 4.0)).unwrap();
        let half_pts: Vec<_> = flat(m, n / 2, 1.0, 2.0)
            .into_iter()
            .map(|p| [p[0], p[1] + 1.0, p[2]])
            .collect();
        let half = Lattice::new(m, n / 2, &half_pts).unwrap();
        let w = [1000.0, 0.0, 0.0];
        let af = influence_matrix(
            &full,
            &bound_edges(&full, Some(w)),
            Core::CutOff { radius: 1e-10 },
            false,
        );
        let ah = influence_matrix(
            &half,
            &bound_edges(&half, Some(w)),
            Core::CutOff { radius: 1e-10 },
            true,
        );
        let rhs_f = vec![-1.0; m * n];
        let mut gf = rhs_f.clone();
        InfluenceSolver::new(&af)
            .unwrap()
            .solve_in_place(&mut gf)
            .unwrap();
        let mut gh = vec![-1.0; m * n / 2];
        InfluenceSolver::new(&ah)
            .unwrap()
            .solve_in_place(&mut gh)
            .unwrap();
        for i in 0..m {
            for j in 0..n / 2 {
                let a = gh[i * (n / 2) + j];
                let b = gf[i * n + n / 2 + j];
                assert!((a - b).abs() < 1e-12 * b.abs(), "{a} {b}");
            }
        }
    }

    /// A square ring of side a: 2√2 Γ/(π a) at its centre, along −n for the lattice's orientation;
    /// the field is symmetric about the ring's mid-planes and its plane.
    #[test]
    fn square_ring_velocity_closed_form_and_symmetry() {
        let a = 0.7;
        let c = [[0.0, 0.0, 0.0], [0.0, a, 0.0], [a, a, 0.0], [a, 0.0, 0.0]];
        let core = Core::CutOff { radius: 1e-12 };
        let ring = |p: [f64; 3]| {
            (0..4).fold([0.0; 3], |u, s| {
                add(u, segment_velocity(p, c[s], c[(s + 1) % 4], core))
            })
        };
        let centre = ring([0.5 * a, 0.5 * a, 0.0]);
        let exact = 2.0 * std::f64::consts::SQRT_2 / (std::f64::consts::PI * a);
        assert!((centre[2] + exact).abs() < 1e-14 * exact && centre[0].abs() < 1e-15);
        let p = [0.2, 0.13, 0.31];
        let u = ring(p);
        let ux = ring([a - p[0], p[1], p[2]]);
        let uy = ring([p[0], a - p[1], p[2]]);
        let uz = ring([p[0], p[1], -p[2]]);
        let close = |x: f64, y: f64| (x - y).abs() < 1e-14 * (1.0 + x.abs());
        assert!(close(ux[0], -u[0]) && close(ux[1], u[1]) && close(ux[2], u[2]));
        assert!(close(uy[0], u[0]) && close(uy[1], -u[1]) && close(uy[2], u[2]));
        assert!(close(uz[0], -u[0]) && close(uz[1], -u[1]) && close(uz[2], u[2]));
    }

    /// The row-major substitution solves A x = b to round-off (checked against the residual and
    /// against faer's own LU solve).
    #[test]
    fn solver_solves_to_round_off() {
        use faer::linalg::solvers::Solve;
        let (m, n) = (5, 9);
        let lat = Lattice::new(m, n, &flat(m, n, 1.0, 3.0)).unwrap();
        let edges = bound_edges(&lat, None);
        let a = influence_matrix(&lat, &edges, Core::CutOff { radius: 1e-8 }, false);
        let np = m * n;
        let b: Vec<f64> = (0..np).map(|k| (k as f64 * 0.37).sin() + 0.1).collect();
        let mut x = b.clone();
        InfluenceSolver::new(&a)
            .unwrap()
            .solve_in_place(&mut x)
            .unwrap();
        let mut reference = faer::Mat::from_fn(np, 1, |i, _| b[i]);
        a.partial_piv_lu().solve_in_place(reference.as_mut());
        let xmax = x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for i in 0..np {
            let r: f64 = b[i] - (0..np).map(|j| a[(i, j)] * x[j]).sum::<f64>();
            assert!(r.abs() < 1e-12, "residual {r}");
            assert!((x[i] - reference[(i, 0)]).abs() < 1e-12 * xmax);
        }
    }

    #[test]
    fn singular_matrix_is_a_typed_error() {
        let a = Mat::from_fn(3, 3, |i, _| i as f64);
        assert!(matches!(
            InfluenceSolver::new(&a),
            Err(VlmError::Singular(_))
        ));
    }
}
