//! Biot–Savart sums over the bound ring grid: the two pairwise kernels a deforming lattice needs
//! every step, the influence matrix (K&P eq. 12.24) and the bound-induced velocity at the bound
//! segment midpoints for the loads (K&P eq. 10.115 summed over the ring edges).
//!
//! The distinct ring edges ([`crate::lattice::ring_grid_edges`]) are the spanwise segments
//! R(i, j) → R(i, j+1) and the chordwise segments R(i, j) → R(i+1, j) of the (M+1)×(N+1) grid of
//! ring points; every grid point ends up to four of them. For one target P the lane kernels
//!
//! 1. take r = P − R(i, j) and |r| at every grid point (one square root per point, where the
//!    segment-by-segment kernels of [`crate::biot_savart`] take one or two per segment);
//! 2. run the segments of each point row in the lanes, consecutive j: the end distances are
//!    contiguous loads from step 1, the per-segment constants contiguous loads, the results
//!    contiguous stores (no stride of a matrix row, no scatter per pair), with the law of
//!    [`crate::biot_savart::lanes`]:
//!
//! ```text
//!     c = r0 × r1,  d1 = r0·r1,  d2 = d1 − |r0|²,  k = Γ/(4π) · (d1 |r2| − d2 |r1|) / (|r1| |r2| D)
//! ```
//!
//!    (D = |c|² + σ²|r0|², or sqrt(D² + δ⁴|r0|⁴) for the Vatistas core; the same mask
//!    `|c|² > ε²|r0|²` as every other build);
//! 3. influence: the row of P is assembled from the edges' normal wash w = k (c · n), ring by ring,
//!    `A(P, ring(i, j)) = w_span(i, j) − w_span(i+1, j) + w_chord(i, j+1) − w_chord(i, j)`
//!    (the ring circulates R(i,j) → R(i,j+1) → R(i+1,j+1) → R(i+1,j));
//!    loads: `u(P) = Σ k c` with the edges' net strengths.
//!
//! **Image across y = 0.** The image of edge A→B is R B → R A (R = diag(1, −1, 1)); since
//! `u_{RA→RB}(P) = −R u_{A→B}(R P)` (the velocity is an axial vector), the reversed image gives
//! `u_image(P) = R u_{A→B}(R P)`: the lane kernels take the image of the whole grid as a second
//! pass at the reflected target (normal R n), on the same distances' layout.
//!
//! The portable build is the reference: segment by segment with the constants of
//! [`crate::biot_savart::SegmentSet`] and `sqrt` and `/`, images as separate segments. The lane
//! builds are pulp's V3 (AVX2 + FMA, 4 lanes), V4 (AVX-512, 8 lanes) and NEON (2 lanes), one
//! source. All are tested equal to the reference to round-off; the eight-lane layout also on
//! AVX2 CPUs through pulp's `V3_512b` (eight lanes as register pairs), since the V4 build cannot
//! run there.

use pulp::{NullaryFnOnce, Simd};
use rayon::prelude::*;

use crate::biot_savart::{
    dot, kernel_packed, reflect_y, segment_constants, Core, KernelPath, INV_FOUR_PI,
};
use crate::lattice::{ring_grid_edges, Lattice, NONE};

/// The lane build one task runs on: a kernel path's, or (tests only) pulp's `V3_512b`, eight f64
/// lanes as pairs of AVX2 registers, which runs the AVX-512 build's lane count and layout on any
/// AVX2 CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Build {
    Path(KernelPath),
    #[cfg(all(test, target_arch = "x86_64"))]
    EightLanesOnAvx2,
}

/// Run the task `job` (an [`Influence`] or a [`Velocity`]) on `build`: pulp's V3 lanes (4 × f64)
/// for AVX2, V4 (8 × f64) for AVX-512 (V3 where pulp finds no V4), NEON (2 × f64) on aarch64,
/// the portable reference elsewhere or where the CPU lacks the features. One lane-generic source
/// for all of them.
macro_rules! run_on {
    ($build:expr, $job:expr) => {{
        let job = $job;
        match $build {
            #[cfg(target_arch = "x86_64")]
            Build::Path(KernelPath::Avx2) => match pulp::x86::V3::try_new() {
                Some(simd) => simd.vectorize(Lanes { simd, job }),
                None => job.portable(),
            },
            // pulp's V4 also needs avx512bw and avx512cd (every AVX-512 server core since
            // Skylake-SP has them); a CPU with the path's features but not those runs V3.
            #[cfg(target_arch = "x86_64")]
            Build::Path(KernelPath::Avx512) => match pulp::x86::V4::try_new() {
                Some(simd) => simd.vectorize(Lanes { simd, job }),
                None => match pulp::x86::V3::try_new() {
                    Some(simd) => simd.vectorize(Lanes { simd, job }),
                    None => job.portable(),
                },
            },
            #[cfg(all(test, target_arch = "x86_64"))]
            Build::EightLanesOnAvx2 => match pulp::x86::V3::try_new() {
                Some(v3) => v3.vectorize(Lanes {
                    simd: pulp::x86::V3_512b(v3),
                    job,
                }),
                None => job.portable(),
            },
            #[cfg(target_arch = "aarch64")]
            Build::Path(KernelPath::Neon) => match pulp::aarch64::Neon::try_new() {
                Some(simd) => simd.vectorize(Lanes { simd, job }),
                None => job.portable(),
            },
            _ => job.portable(),
        }
    }};
}

/// The bound ring grid of one geometry, laid out for the lane kernels: point rows and edge rows
/// padded to `stride` (a multiple of 8 lanes with room for the shifted loads of the spanwise rows).
#[derive(Debug, Clone)]
pub struct RingGrid {
    m: usize,
    n: usize,
    stride: usize,
    /// Ring points R(i, j) in edge order's indexing (`i·(n+1) + j`), for the portable build.
    points: Vec<[f64; 3]>,
    /// Point coordinates, `i·stride + j` (padding repeats the row's last point).
    px: [Vec<f64>; 3],
    /// Spanwise edges (m+1 rows of n) and chordwise edges (m rows of n+1), `i·stride + j`.
    span: EdgeRows,
    chord: EdgeRows,
    /// Segment constants in [`ring_grid_edges`] order, for the portable build.
    packed: Vec<[f64; 12]>,
    core: Core,
    kind: u8,
}

/// Per-edge constants of a set of edge rows (padding: zero-length edges, which the mask zeroes).
#[derive(Debug, Clone)]
struct EdgeRows {
    r0: [Vec<f64>; 3],
    r0_sq: Vec<f64>,
    threshold: Vec<f64>,
    sigma: Vec<f64>,
    core4: Vec<f64>,
}

impl EdgeRows {
    fn zeros(len: usize) -> Self {
        let z = || vec![0.0; len];
        Self {
            r0: [z(), z(), z()],
            r0_sq: z(),
            threshold: z(),
            sigma: z(),
            core4: z(),
        }
    }

    fn all(&self) -> [&[f64]; 7] {
        [
            &self.r0[0],
            &self.r0[1],
            &self.r0[2],
            &self.r0_sq,
            &self.threshold,
            &self.sigma,
            &self.core4,
        ]
    }

    fn set(&mut self, o: usize, s: &[f64; 12]) {
        for d in 0..3 {
            self.r0[d][o] = s[3 + d];
        }
        self.threshold[o] = s[7];
        self.sigma[o] = s[8];
        self.core4[o] = s[9];
        self.r0_sq[o] = s[10];
    }
}

/// True when `edges` (end points and rings) are exactly the lattice's own ring grid in
/// [`ring_grid_edges`] order, as [`crate::influence::bound_edges`] gives them without a steady wake.
pub fn is_ring_grid(lattice: &Lattice, edges: &[crate::influence::BoundEdge]) -> bool {
    let rp = lattice.ring_points();
    let grid = ring_grid_edges(lattice.m(), lattice.n());
    grid.len() == edges.len()
        && grid.iter().zip(edges).all(|(g, e)| {
            e.a == rp[g.a] && e.b == rp[g.b] && e.plus == g.plus && e.minus == g.minus
        })
}

impl RingGrid {
    /// The grid of `lattice`'s ring points with the kernel regularisation `core`.
    pub fn new(lattice: &Lattice, core: Core) -> Self {
        let (m, n) = (lattice.m(), lattice.n());
        let w = n + 1;
        let stride = w.div_ceil(8) * 8 + 8;
        let points = lattice.ring_points().to_vec();
        let mut px = [
            vec![0.0; (m + 1) * stride],
            vec![0.0; (m + 1) * stride],
            vec![0.0; (m + 1) * stride],
        ];
        for i in 0..=m {
            for j in 0..stride {
                let p = points[i * w + j.min(n)];
                for d in 0..3 {
                    px[d][i * stride + j] = p[d];
                }
            }
        }
        let packed: Vec<[f64; 12]> = ring_grid_edges(m, n)
            .iter()
            .map(|e| segment_constants(points[e.a], points[e.b], 1.0, core))
            .collect();
        let mut span = EdgeRows::zeros((m + 1) * stride);
        let mut chord = EdgeRows::zeros(m * stride);
        for i in 0..=m {
            for j in 0..n {
                span.set(i * stride + j, &packed[i * n + j]);
            }
        }
        for i in 0..m {
            for j in 0..w {
                chord.set(i * stride + j, &packed[(m + 1) * n + i * w + j]);
            }
        }
        Self {
            m,
            n,
            stride,
            points,
            px,
            span,
            chord,
            packed,
            core,
            kind: core_kind(core),
        }
    }

    /// Edges in the grid: (M+1)N spanwise and M(N+1) chordwise.
    pub fn n_edges(&self) -> usize {
        (self.m + 1) * self.n + self.m * (self.n + 1)
    }

    /// The influence matrix (row-major, `n_panels²`) of the grid's rings of unit circulation on
    /// `targets` along `normals` (one row per target), with the images across y = 0 when `mirror`.
    /// Rows in parallel (rayon), each on the build `path` (the portable one when this CPU lacks it).
    pub fn influence_rows(
        &self,
        path: KernelPath,
        targets: &[[f64; 3]],
        normals: &[[f64; 3]],
        mirror: bool,
    ) -> Vec<f64> {
        self.influence_rows_on(Build::Path(path.or_portable()), targets, normals, mirror)
    }

    /// [`Self::influence_rows`] on the lane build `build`.
    fn influence_rows_on(
        &self,
        build: Build,
        targets: &[[f64; 3]],
        normals: &[[f64; 3]],
        mirror: bool,
    ) -> Vec<f64> {
        let np = self.m * self.n;
        let nt = targets.len().min(normals.len());
        let mut a = vec![0.0; nt * np];
        if np == 0 {
            return a;
        }
        a.par_chunks_mut(ROWS_PER_TASK * np)
            .zip(targets[..nt].par_chunks(ROWS_PER_TASK))
            .zip(normals[..nt].par_chunks(ROWS_PER_TASK))
            .for_each(|((rows, t), nv)| {
                let job = Influence {
                    grid: self,
                    targets: t,
                    normals: nv,
                    mirror,
                    out: rows,
                };
                run_on!(build, job);
            });
        a
    }

    /// Velocity induced at each target by the grid's edges carrying the net circulations
    /// `strengths` (m²/s, [`ring_grid_edges`] order), with the images across y = 0 when `mirror`;
    /// `out` is overwritten. Targets in parallel (rayon), on the build `path`.
    pub fn induced_velocities(
        &self,
        path: KernelPath,
        strengths: &[f64],
        targets: &[[f64; 3]],
        mirror: bool,
        out: &mut [[f64; 3]],
    ) {
        let build = Build::Path(path.or_portable());
        self.induced_velocities_on(build, strengths, targets, mirror, out)
    }

    /// [`Self::induced_velocities`] on the lane build `build`.
    fn induced_velocities_on(
        &self,
        build: Build,
        strengths: &[f64],
        targets: &[[f64; 3]],
        mirror: bool,
        out: &mut [[f64; 3]],
    ) {
        assert_eq!(strengths.len(), self.n_edges(), "one strength per edge");
        let (m, n, stride) = (self.m, self.n, self.stride);
        // Γ/(4π) per edge in the padded row layout (zero in the padding).
        let mut g_span = vec![0.0; (m + 1) * stride];
        let mut g_chord = vec![0.0; m * stride];
        for i in 0..=m {
            for j in 0..n {
                g_span[i * stride + j] = strengths[i * n + j] * INV_FOUR_PI;
            }
        }
        for i in 0..m {
            for j in 0..=n {
                g_chord[i * stride + j] = strengths[(m + 1) * n + i * (n + 1) + j] * INV_FOUR_PI;
            }
        }
        let (span, chord) = (
            Strengths::new(&self.span, &g_span),
            Strengths::new(&self.chord, &g_chord),
        );
        let nt = targets.len().min(out.len());
        out[..nt]
            .par_chunks_mut(TARGETS_PER_TASK)
            .zip(targets[..nt].par_chunks(TARGETS_PER_TASK))
            .for_each(|(o, t)| {
                let job = Velocity {
                    grid: self,
                    strengths,
                    span: &span,
                    chord: &chord,
                    targets: t,
                    mirror,
                    out: o,
                };
                run_on!(build, job);
            });
    }
}

/// Influence rows per rayon task.
const ROWS_PER_TASK: usize = 16;
/// Velocity targets per rayon task.
const TARGETS_PER_TASK: usize = 32;

/// One task of [`RingGrid::influence_rows`].
struct Influence<'a> {
    grid: &'a RingGrid,
    targets: &'a [[f64; 3]],
    normals: &'a [[f64; 3]],
    mirror: bool,
    out: &'a mut [f64],
}

/// One task of [`RingGrid::induced_velocities`].
struct Velocity<'a> {
    grid: &'a RingGrid,
    strengths: &'a [f64],
    span: &'a Strengths,
    chord: &'a Strengths,
    targets: &'a [[f64; 3]],
    mirror: bool,
    out: &'a mut [[f64; 3]],
}

impl Influence<'_> {
    /// The reference: every edge (and image) at every target with `sqrt` and `/`, added to its
    /// two rings' columns with ±1 (the assembly of [`crate::influence::influence_matrix_rows`]).
    fn portable(self) {
        let g = self.grid;
        let np = g.m * g.n;
        let edges = ring_grid_edges(g.m, g.n);
        let images: Vec<[f64; 12]> = if self.mirror {
            edges
                .iter()
                .map(|e| {
                    let (a, b) = (g.points[e.a], g.points[e.b]);
                    segment_constants(reflect_y(b), reflect_y(a), 1.0, g.core)
                })
                .collect()
        } else {
            Vec::new()
        };
        for ((row, p), nv) in self.out.chunks_mut(np).zip(self.targets).zip(self.normals) {
            row.iter_mut().for_each(|v| *v = 0.0);
            for (k, (e, s)) in edges.iter().zip(&g.packed).enumerate() {
                let mut v = dot(kernel_packed(*p, s), *nv);
                if self.mirror {
                    v += dot(kernel_packed(*p, &images[k]), *nv);
                }
                if e.plus != NONE {
                    row[e.plus] += v;
                }
                if e.minus != NONE {
                    row[e.minus] -= v;
                }
            }
        }
    }
}

impl Velocity<'_> {
    /// The reference: every edge (and image) of nonzero strength at every target, `sqrt` and `/`.
    fn portable(self) {
        let g = self.grid;
        let edges = ring_grid_edges(g.m, g.n);
        let segs: Vec<[f64; 12]> = edges
            .iter()
            .zip(self.strengths)
            .map(|(e, &st)| segment_constants(g.points[e.a], g.points[e.b], st, g.core))
            .collect();
        let images: Vec<[f64; 12]> = if self.mirror {
            edges
                .iter()
                .zip(self.strengths)
                .map(|(e, &st)| {
                    let (a, b) = (g.points[e.a], g.points[e.b]);
                    segment_constants(reflect_y(b), reflect_y(a), st, g.core)
                })
                .collect()
        } else {
            Vec::new()
        };
        for (o, p) in self.out.iter_mut().zip(self.targets) {
            let mut u = [0.0; 3];
            for s in segs.iter().chain(&images).filter(|s| s[6] != 0.0) {
                let v = kernel_packed(*p, s);
                for d in 0..3 {
                    u[d] += v[d];
                }
            }
            *o = u;
        }
    }
}

/// A task run under `S`'s features by `S::vectorize`, so that pulp's lane operations compile to
/// that CPU's instructions.
struct Lanes<S, J> {
    simd: S,
    job: J,
}

/// Core kinds of the lane kernels: `D = |c|²`, `|c|² + σ²|r0|²`, `sqrt((|c|² + σ²|r0|²)² + δ⁴|r0|⁴)`.
const CUT_OFF: u8 = 0;
const SMOOTHED: u8 = 1;
const VATISTAS: u8 = 2;

fn core_kind(core: Core) -> u8 {
    match core {
        Core::CutOff { .. } => CUT_OFF,
        Core::Smoothed { .. } => SMOOTHED,
        Core::Vatistas { .. } => VATISTAS,
    }
}

/// r = P − R and |r| at every grid point, in the grid's padded row layout.
struct Distances {
    r: [Vec<f64>; 3],
    norm: Vec<f64>,
}

impl Distances {
    fn new(grid: &RingGrid) -> Self {
        let len = (grid.m + 1) * grid.stride;
        Self {
            r: [vec![0.0; len], vec![0.0; len], vec![0.0; len]],
            norm: vec![0.0; len],
        }
    }
}

/// The lanes at `v[o..o + lanes]`. Every offset the kernels form stays inside the arrays of
/// [`RingGrid::new`], [`Distances::new`] and the tasks' buffers, which [`check_layout`] asserts
/// once per task: rows padded to `stride ≥ n + lanes` (n + 9 for any lanes ≤ 8), so a spanwise row reads at most
/// `n + lanes` past its start and a chordwise row one row on. The per-load bounds checks cost
/// more than the arithmetic here, hence the unchecked read.
#[inline(always)]
fn ld<S: Simd>(v: &[f64], o: usize) -> S::f64s {
    debug_assert!(o + S::F64_LANES <= v.len());
    // SAFETY: o + lanes <= v.len() (check_layout); S::f64s is plain f64 lanes, read unaligned.
    unsafe { (v.as_ptr().add(o) as *const S::f64s).read_unaligned() }
}

#[inline(always)]
fn st<S: Simd>(v: &mut [f64], o: usize, x: S::f64s) {
    debug_assert!(o + S::F64_LANES <= v.len());
    // SAFETY: as in `ld`.
    unsafe { (v.as_mut_ptr().add(o) as *mut S::f64s).write_unaligned(x) }
}

/// The lengths every unchecked offset of the lane kernels relies on (see [`ld`]).
fn check_layout(g: &RingGrid, lanes: usize, point_rows: &[&[f64]], edge_rows: &[&[f64]]) {
    let s = g.stride;
    assert!(s >= g.n + lanes);
    let (span, chord) = ((g.m + 1) * s, g.m * s);
    for v in point_rows {
        assert_eq!(v.len(), span);
    }
    for v in edge_rows {
        assert!(v.len() == span || v.len() == chord);
    }
    for v in g
        .span
        .all()
        .iter()
        .chain(&[&g.px[0][..], &g.px[1], &g.px[2]])
    {
        assert_eq!(v.len(), span);
    }
    for v in g.chord.all() {
        assert_eq!(v.len(), chord);
    }
}

/// Step 1 of the module documentation for the target `t`.
#[inline(always)]
fn distances<S: Simd>(simd: S, g: &RingGrid, t: [f64; 3], dist: &mut Distances) {
    let lanes = S::F64_LANES;
    let cols = (g.n + 1).div_ceil(lanes) * lanes;
    let tv = [
        simd.splat_f64s(t[0]),
        simd.splat_f64s(t[1]),
        simd.splat_f64s(t[2]),
    ];
    for i in 0..=g.m {
        for j in (0..cols).step_by(lanes) {
            let o = i * g.stride + j;
            let r = [
                simd.sub_f64s(tv[0], ld::<S>(&g.px[0], o)),
                simd.sub_f64s(tv[1], ld::<S>(&g.px[1], o)),
                simd.sub_f64s(tv[2], ld::<S>(&g.px[2], o)),
            ];
            let q = simd.mul_add_f64s(
                r[2],
                r[2],
                simd.mul_add_f64s(r[1], r[1], simd.mul_f64s(r[0], r[0])),
            );
            for d in 0..3 {
                st::<S>(&mut dist.r[d], o, r[d]);
            }
            st::<S>(&mut dist.norm, o, simd.sqrt_f64s(q));
        }
    }
}

/// The common part of a lane of segments at `o` of `rows` whose ends' distances sit at `o`, `o2`:
/// r1, `c = r0 × r1` (exactly zero for a zero-length padding edge), the mask `|c|² > ε²|r0|²`,
/// `n2 − n1`, n1 and the denominator `Q = |r1| |r2| D` of the core.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn geometry<S: Simd, const CORE: u8>(
    simd: S,
    dist: &Distances,
    rows: &EdgeRows,
    o: usize,
    o2: usize,
) -> (
    [S::f64s; 3],
    [S::f64s; 3],
    S::m64s,
    S::f64s,
    S::f64s,
    S::f64s,
) {
    let r1 = [
        ld::<S>(&dist.r[0], o),
        ld::<S>(&dist.r[1], o),
        ld::<S>(&dist.r[2], o),
    ];
    let r0 = [
        ld::<S>(&rows.r0[0], o),
        ld::<S>(&rows.r0[1], o),
        ld::<S>(&rows.r0[2], o),
    ];
    let c = [
        simd.negate_mul_add_f64s(r0[2], r1[1], simd.mul_f64s(r0[1], r1[2])),
        simd.negate_mul_add_f64s(r0[0], r1[2], simd.mul_f64s(r0[2], r1[0])),
        simd.negate_mul_add_f64s(r0[1], r1[0], simd.mul_f64s(r0[0], r1[1])),
    ];
    let c2 = simd.mul_add_f64s(
        c[2],
        c[2],
        simd.mul_add_f64s(c[1], c[1], simd.mul_f64s(c[0], c[0])),
    );
    let mask = simd.greater_than_f64s(c2, ld::<S>(&rows.threshold, o));
    let dd = match CORE {
        CUT_OFF => c2,
        SMOOTHED => simd.add_f64s(c2, ld::<S>(&rows.sigma, o)),
        _ => {
            let cs = simd.add_f64s(c2, ld::<S>(&rows.sigma, o));
            simd.sqrt_f64s(simd.mul_add_f64s(cs, cs, ld::<S>(&rows.core4, o)))
        }
    };
    let n1 = ld::<S>(&dist.norm, o);
    let n2 = ld::<S>(&dist.norm, o2);
    let q = simd.mul_f64s(simd.mul_f64s(n1, n2), dd);
    (r1, c, mask, simd.sub_f64s(n2, n1), n1, q)
}

/// Numerator and denominator of the normal wash of one lane of edges along `nv` (divided by 4π):
/// `(d1 (|r2| − |r1|) + |r0|² |r1|) (c · n)` and `Q`, with the mask.
#[inline(always)]
fn wash_terms<S: Simd, const CORE: u8>(
    simd: S,
    dist: &Distances,
    rows: &EdgeRows,
    o: usize,
    o2: usize,
    nvv: [S::f64s; 3],
) -> (S::f64s, S::f64s, S::m64s) {
    let (r1, c, mask, dn, n1, q) = geometry::<S, CORE>(simd, dist, rows, o, o2);
    let d1 = simd.mul_add_f64s(
        ld::<S>(&rows.r0[2], o),
        r1[2],
        simd.mul_add_f64s(
            ld::<S>(&rows.r0[1], o),
            r1[1],
            simd.mul_f64s(ld::<S>(&rows.r0[0], o), r1[0]),
        ),
    );
    let num = simd.mul_add_f64s(d1, dn, simd.mul_f64s(ld::<S>(&rows.r0_sq, o), n1));
    let cn = simd.mul_add_f64s(
        c[2],
        nvv[2],
        simd.mul_add_f64s(c[1], nvv[1], simd.mul_f64s(c[0], nvv[0])),
    );
    (simd.mul_f64s(num, cn), q, mask)
}

/// `num / Q` where `mask`, else 0.
#[inline(always)]
fn quotient<S: Simd>(simd: S, (n, q, m): (S::f64s, S::f64s, S::m64s)) -> S::f64s {
    simd.select_f64s(m, simd.div_f64s(n, q), simd.splat_f64s(0.0))
}

/// The normal wash of one row of `count` edges starting at `o0`, added to `w`.
#[inline(always)]
fn wash_row<S: Simd, const CORE: u8>(
    simd: S,
    dist: &Distances,
    rows: &EdgeRows,
    (o0, count, step): (usize, usize, usize),
    nvv: [S::f64s; 3],
    w: &mut [f64],
) {
    for j in (0..count).step_by(S::F64_LANES) {
        let o = o0 + j;
        let v = quotient(
            simd,
            wash_terms::<S, CORE>(simd, dist, rows, o, o + step, nvv),
        );
        st::<S>(w, o, simd.add_f64s(ld::<S>(w, o), v));
    }
}

/// Normal wash of every edge at the target whose distances are in `dist`, along `nv` (already
/// divided by 4π), added to `w_span` / `w_chord`:
/// `w = (d1 (|r2| − |r1|) + |r0|² |r1|) (c · n) / (|r1| |r2| D)`, d1 = r0·r1.
#[inline(always)]
fn wash<S: Simd, const CORE: u8>(
    simd: S,
    g: &RingGrid,
    dist: &Distances,
    nv: [f64; 3],
    w_span: &mut [f64],
    w_chord: &mut [f64],
) {
    let nvv = [
        simd.splat_f64s(nv[0]),
        simd.splat_f64s(nv[1]),
        simd.splat_f64s(nv[2]),
    ];
    let s = g.stride;
    for i in 0..=g.m {
        wash_row::<S, CORE>(simd, dist, &g.span, (i * s, g.n, 1), nvv, w_span);
    }
    for i in 0..g.m {
        wash_row::<S, CORE>(simd, dist, &g.chord, (i * s, g.n + 1, s), nvv, w_chord);
    }
}

/// The edges' strengths for [`velocity`], per edge row: Γ/(4π) r0 and Γ/(4π) |r0|².
struct Strengths {
    g_r0: [Vec<f64>; 3],
    g_r0_sq: Vec<f64>,
}

impl Strengths {
    fn new(rows: &EdgeRows, g: &[f64]) -> Self {
        Self {
            g_r0: std::array::from_fn(|d| rows.r0[d].iter().zip(g).map(|(r, g)| g * r).collect()),
            g_r0_sq: rows.r0_sq.iter().zip(g).map(|(r, g)| g * r).collect(),
        }
    }
}

/// Numerator `g d1 (|r2| − |r1|) + g |r0|² |r1|` (g d1 = (g r0)·r1), `Q`, the mask and `c` of one
/// lane of edges of [`velocity`].
#[inline(always)]
#[allow(clippy::type_complexity)]
fn vel_terms<S: Simd, const CORE: u8>(
    simd: S,
    dist: &Distances,
    rows: &EdgeRows,
    st: &Strengths,
    o: usize,
    o2: usize,
) -> ((S::f64s, S::f64s, S::m64s), [S::f64s; 3]) {
    let (r1, c, mask, dn, n1, q) = geometry::<S, CORE>(simd, dist, rows, o, o2);
    let gd1 = simd.mul_add_f64s(
        ld::<S>(&st.g_r0[2], o),
        r1[2],
        simd.mul_add_f64s(
            ld::<S>(&st.g_r0[1], o),
            r1[1],
            simd.mul_f64s(ld::<S>(&st.g_r0[0], o), r1[0]),
        ),
    );
    let num = simd.mul_add_f64s(gd1, dn, simd.mul_f64s(ld::<S>(&st.g_r0_sq, o), n1));
    ((num, q, mask), c)
}

/// The velocity of one row of `count` edges starting at `o0`, added to `u`.
#[inline(always)]
fn vel_row<S: Simd, const CORE: u8>(
    simd: S,
    dist: &Distances,
    rows: &EdgeRows,
    st: &Strengths,
    (o0, count, step): (usize, usize, usize),
    u: &mut [S::f64s; 3],
) {
    for j in (0..count).step_by(S::F64_LANES) {
        let o = o0 + j;
        let (t, c) = vel_terms::<S, CORE>(simd, dist, rows, st, o, o + step);
        let k = quotient(simd, t);
        for d in 0..3 {
            u[d] = simd.mul_add_f64s(k, c[d], u[d]);
        }
    }
}

/// Velocity of every edge at the target whose distances are in `dist`:
/// `u = Σ g (d1 (|r2| − |r1|) + |r0|² |r1|) c / (|r1| |r2| D)` with g = Γ/(4π).
#[inline(always)]
fn velocity<S: Simd, const CORE: u8>(
    simd: S,
    g: &RingGrid,
    dist: &Distances,
    gs: &Strengths,
    gc: &Strengths,
) -> [f64; 3] {
    let s = g.stride;
    let zero = simd.splat_f64s(0.0);
    let mut u = [zero; 3];
    for i in 0..=g.m {
        vel_row::<S, CORE>(simd, dist, &g.span, gs, (i * s, g.n, 1), &mut u);
    }
    for i in 0..g.m {
        vel_row::<S, CORE>(simd, dist, &g.chord, gc, (i * s, g.n + 1, s), &mut u);
    }
    [
        simd.reduce_sum_f64s(u[0]),
        simd.reduce_sum_f64s(u[1]),
        simd.reduce_sum_f64s(u[2]),
    ]
}

/// [`velocity`] for the grid's core.
#[inline(always)]
fn velocity_of_kind<S: Simd>(
    simd: S,
    g: &RingGrid,
    dist: &Distances,
    gs: &Strengths,
    gc: &Strengths,
) -> [f64; 3] {
    match g.kind {
        CUT_OFF => velocity::<S, CUT_OFF>(simd, g, dist, gs, gc),
        SMOOTHED => velocity::<S, SMOOTHED>(simd, g, dist, gs, gc),
        _ => velocity::<S, VATISTAS>(simd, g, dist, gs, gc),
    }
}

impl<S: Simd> NullaryFnOnce for Lanes<S, Influence<'_>> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let (simd, job) = (self.simd, self.job);
        let g = job.grid;
        let (m, n, s) = (g.m, g.n, g.stride);
        let mut dist = Distances::new(g);
        let mut w_span = vec![0.0; (m + 1) * s];
        let mut w_chord = vec![0.0; m * s];
        check_layout(
            g,
            S::F64_LANES,
            &[&dist.r[0], &dist.r[1], &dist.r[2], &dist.norm, &w_span],
            &[&w_chord],
        );
        for ((row, p), nv) in job.out.chunks_mut(m * n).zip(job.targets).zip(job.normals) {
            w_span.iter_mut().for_each(|v| *v = 0.0);
            w_chord.iter_mut().for_each(|v| *v = 0.0);
            let nq = [
                nv[0] * INV_FOUR_PI,
                nv[1] * INV_FOUR_PI,
                nv[2] * INV_FOUR_PI,
            ];
            let images = [(*p, nq), (reflect_y(*p), reflect_y(nq))];
            for &(t, tn) in &images[..1 + job.mirror as usize] {
                distances(simd, g, t, &mut dist);
                match g.kind {
                    CUT_OFF => wash::<S, CUT_OFF>(simd, g, &dist, tn, &mut w_span, &mut w_chord),
                    SMOOTHED => wash::<S, SMOOTHED>(simd, g, &dist, tn, &mut w_span, &mut w_chord),
                    _ => wash::<S, VATISTAS>(simd, g, &dist, tn, &mut w_span, &mut w_chord),
                }
            }
            for i in 0..m {
                let (ra, rb) = (
                    &w_span[i * s..i * s + n],
                    &w_span[(i + 1) * s..(i + 1) * s + n],
                );
                let rc = &w_chord[i * s..i * s + n + 1];
                for (j, a) in row[i * n..(i + 1) * n].iter_mut().enumerate() {
                    *a = (ra[j] - rb[j]) + (rc[j + 1] - rc[j]);
                }
            }
        }
    }
}

impl<S: Simd> NullaryFnOnce for Lanes<S, Velocity<'_>> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let (simd, job) = (self.simd, self.job);
        let g = job.grid;
        let mut dist = Distances::new(g);
        let (gs, gc) = (job.span, job.chord);
        check_layout(
            g,
            S::F64_LANES,
            &[&dist.r[0], &dist.r[1], &dist.r[2], &dist.norm],
            &[
                &gs.g_r0[0],
                &gs.g_r0[1],
                &gs.g_r0[2],
                &gs.g_r0_sq,
                &gc.g_r0[0],
                &gc.g_r0[1],
                &gc.g_r0[2],
                &gc.g_r0_sq,
            ],
        );
        assert!(gs.g_r0_sq.len() == (g.m + 1) * g.stride && gc.g_r0_sq.len() == g.m * g.stride);
        for (o, p) in job.out.iter_mut().zip(job.targets) {
            distances(simd, g, *p, &mut dist);
            let mut u = velocity_of_kind(simd, g, &dist, gs, gc);
            if job.mirror {
                distances(simd, g, reflect_y(*p), &mut dist);
                let ui = velocity_of_kind(simd, g, &dist, gs, gc);
                u[0] += ui[0];
                u[1] -= ui[1];
                u[2] += ui[2];
            }
            *o = u;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::biot_savart::{norm, SegmentSet};
    use crate::influence::{bound_edges, edge_assembly, influence_matrix_rows_with};

    /// Lane builds the tests run besides the CPU's paths: the eight-lane layout of the AVX-512
    /// build, emulated on AVX2 (where this CPU has AVX2), so that an AVX2 machine tests it too.
    fn extra_builds() -> Vec<Build> {
        #[cfg(target_arch = "x86_64")]
        if KernelPath::Avx2.is_available() {
            return vec![Build::EightLanesOnAvx2];
        }
        Vec::new()
    }

    /// A twisted, cambered, swept (m+1)×(n+1) corner grid with y from `y0`.
    fn wavy(m: usize, n: usize, y0: f64) -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for i in 0..=m {
            for j in 0..=n {
                let (x, y) = (0.3 * i as f64 / m as f64, y0 + 0.9 * j as f64 / n as f64);
                v.push([
                    x + 0.2 * y,
                    y + 0.01 * (5.0 * x).sin(),
                    0.03 * (3.0 * y).sin() * (1.0 + x) + 0.02 * x * x,
                ]);
            }
        }
        v
    }

    /// The lane builds' influence matrix equals the edge-by-edge portable assembly to 1e-13 of the
    /// largest entry (cut-off, smoothed and Vatistas cores; with and without the image across
    /// y = 0; lattices whose spanwise counts end inside a register and on its boundary).
    #[test]
    fn influence_rows_of_every_path_equal_the_edge_assembly() {
        for (m, n) in [(4, 7), (3, 8), (1, 1), (13, 30)] {
            let lat = Lattice::new(m, n, &wavy(m, n, 0.05)).unwrap();
            let edges = bound_edges(&lat, None);
            assert!(is_ring_grid(&lat, &edges));
            for (core, mirror) in [
                (Core::CutOff { radius: 1e-8 }, false),
                (Core::CutOff { radius: 1e-8 }, true),
                (Core::Smoothed { radius: 0.01 }, true),
                (Core::Vatistas { radius: 0.02 }, false),
            ] {
                let reference = edge_assembly(KernelPath::Portable, &lat, &edges, core, mirror);
                let scale = reference.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let grid = RingGrid::new(&lat, core);
                for path in KernelPath::available() {
                    let a =
                        grid.influence_rows(path, lat.collocation_points(), lat.normals(), mirror);
                    let b = influence_matrix_rows_with(path, &lat, &edges, core, mirror);
                    assert_eq!(a, b);
                    for (x, y) in reference.iter().zip(&a) {
                        assert!(
                            (x - y).abs() <= 1e-13 * scale,
                            "{path} {m}x{n} {core:?} {mirror}: {x} {y}"
                        );
                    }
                }
                for build in extra_builds() {
                    let (c, nv) = (lat.collocation_points(), lat.normals());
                    let a = grid.influence_rows_on(build, c, nv, mirror);
                    for (x, y) in reference.iter().zip(&a) {
                        assert!(
                            (x - y).abs() <= 1e-13 * scale,
                            "{build:?} {m}x{n} {core:?} {mirror}: {x} {y}"
                        );
                    }
                }
            }
        }
    }

    /// The grid's velocities equal the portable summed Biot–Savart kernel over the same segments
    /// (images pushed as segments) at the bound midpoints (where each edge's own midpoint must see
    /// zero) and at points off the surface. Tolerance 1e-12 of the largest velocity: at a midpoint
    /// the next edge of the same row is nearly collinear (h/|r0| ~ 1e-2 on the curved 13 x 30
    /// grid), and the difference of its two end terms loses digits in every build; the
    /// segment-by-segment AVX2 build differs from the portable one by the same 1.1e-13 there.
    #[test]
    fn velocities_of_every_path_equal_the_segment_sum() {
        for (m, n) in [(4, 7), (2, 9), (13, 30)] {
            let lat = Lattice::new(m, n, &wavy(m, n, 0.02)).unwrap();
            let edges = bound_edges(&lat, None);
            let strengths: Vec<f64> = (0..edges.len())
                .map(|k| {
                    if k % 11 == 3 {
                        0.0
                    } else {
                        (0.37 * k as f64).sin()
                    }
                })
                .collect();
            let mut targets: Vec<[f64; 3]> = edges
                .iter()
                .map(|e| crate::biot_savart::scale(crate::biot_savart::add(e.a, e.b), 0.5))
                .collect();
            targets.extend(
                lat.collocation_points()
                    .iter()
                    .map(|p| [p[0], p[1], p[2] + 0.05]),
            );
            for (core, mirror) in [
                (Core::CutOff { radius: 1e-9 }, false),
                (Core::CutOff { radius: 1e-9 }, true),
                (Core::Smoothed { radius: 0.01 }, true),
                (Core::Vatistas { radius: 0.02 }, true),
            ] {
                let mut set = SegmentSet::new();
                for (e, &s) in edges.iter().zip(&strengths) {
                    set.push_mirrored(e.a, e.b, s, core, mirror);
                }
                let mut reference = vec![[0.0; 3]; targets.len()];
                crate::biot_savart::induced_velocities_with(
                    KernelPath::Portable,
                    &targets,
                    &set,
                    &mut reference,
                );
                let scale = reference.iter().map(|v| norm(*v)).fold(0.0, f64::max);
                let grid = RingGrid::new(&lat, core);
                let builds = KernelPath::available().into_iter().map(Build::Path);
                for build in builds.chain(extra_builds()) {
                    let mut u = vec![[f64::NAN; 3]; targets.len()];
                    grid.induced_velocities_on(build, &strengths, &targets, mirror, &mut u);
                    for (x, y) in reference.iter().zip(&u) {
                        for d in 0..3 {
                            assert!(
                                (x[d] - y[d]).abs() <= 1e-12 * scale,
                                "{build:?} {m}x{n} {core:?} {mirror}: {x:?} {y:?}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn other_edge_lists_are_not_the_ring_grid() {
        let lat = Lattice::new(2, 3, &wavy(2, 3, 0.0)).unwrap();
        assert!(!is_ring_grid(
            &lat,
            &bound_edges(&lat, Some([100.0, 0.0, 0.0]))
        ));
        let mut e = bound_edges(&lat, None);
        e.swap(0, 1);
        assert!(!is_ring_grid(&lat, &e));
    }
}
