//! Induced velocity of straight vortex segments (Katz & Plotkin §10.4.5, eq. 10.115; program VORTXL).
//!
//! For a segment A→B of circulation Γ and a target P, with r1 = P − A, r2 = P − B, r0 = B − A and
//! c = r1 × r2 (|c| = h |r0|, h the distance of P from the segment's line):
//!
//! ```text
//!     u = Γ/(4π) · f · r0·(r1/|r1| − r2/|r2|) · c ,     f = 1/|c|²           (K&P eq. 10.115)
//! ```
//!
//! ## Regularisation ([`Core`])
//! All cores are written as one factor `f = 1/sqrt((|c|² + σ²|r0|²)² + δ⁴|r0|⁴)` with a mask
//! `|c|² > ε²|r0|²`:
//! - [`Core::CutOff`] (δ = 0): the plain Biot–Savart law, set to zero when P lies within the cut-off
//!   radius ε of the segment's line (K&P's `RCUT` test in VORTXL: "if r1, r2 or |r1×r2|² < ε, u = 0").
//!   Used for everything evaluated on the lifting surface (bound and wake on collocation points and
//!   on bound segment midpoints, where a segment's own midpoint must see zero self-induction).
//! - [`Core::Vatistas`] (δ = r_c): the n = 2 Vatistas core, v_θ = Γ h / (2π sqrt(r_c⁴ + h⁴)), whose
//!   straight-segment form is exactly the factor above (multiply K&P's 1/h by h²/sqrt(r_c⁴ + h⁴)).
//!   It keeps wake–wake and bound–wake velocities bounded (|u| ≤ Γ/(2π r_c)·O(1)) so a free wake
//!   does not blow up when two filaments pass close to each other. Points on the line itself
//!   (|c|² below a tiny ε) still get zero, where the Vatistas velocity vanishes anyway.
//! - [`Core::Smoothed`] (σ = r_c): the algebraic core `f = 1/(|c|² + r_c²|r0|²)` (van Garrel 2003,
//!   the kernel of PteraSoftware with its r_c = 0.03 mean chord), offered to compare like with like.
//!
//! ## Kernels
//! [`induced_velocities`] sums the velocity of many segments (a [`SegmentSet`], strengths and cores
//! stored per segment) at many targets, in parallel over targets with rayon. On x86-64 with
//! AVX-512F it runs [`avx512`]: eight targets in the lanes of a zmm register, one segment broadcast
//! per iteration, square roots and the division by `rsqrt14` estimates refined by one
//! fourth-order Newton–Raphson step (relative error below 2⁻⁵⁵, i.e. full f64 accuracy). With
//! AVX2 + FMA or NEON it runs the [`lanes`] build (pulp, one generic source), and there it first
//! takes the straight runs out of the set ([`SegmentSet::straight_runs`]: a prescribed wake's
//! columns and rows, a flat wing's edges) and sums each as one line, telescoped to one root and
//! one division per point ([`StraightRun`]; the 13 × 30 step with 400 rigid wake rows in half the
//! time). The portable loop (`sqrt` and `/`, segment by segment) is the reference (or forced with
//! `COROFSI_KERNELS=portable`); every build is tested equal to it to round-off.

pub use kernel_dispatch::KernelPath;
use rayon::prelude::*;

/// 1/(4π), applied once per segment to its strength.
pub const INV_FOUR_PI: f64 = 0.079_577_471_545_947_67;

/// Regularisation of a segment's velocity field (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Core {
    /// Plain Biot–Savart, zero within `radius` (m) of the segment's line (Katz & Plotkin).
    CutOff { radius: f64 },
    /// Vatistas n = 2 core of radius `radius` (m); zero only exactly on the line.
    Vatistas { radius: f64 },
    /// Algebraic core 1/(h² + r_c²) in place of 1/h² (van Garrel); zero only exactly on the line.
    Smoothed { radius: f64 },
}

impl Core {
    /// The per-segment constants `(mask threshold ε²|r0|², σ²|r0|², δ⁴|r0|⁴)`.
    #[inline]
    fn constants(self, r0_sq: f64) -> (f64, f64, f64) {
        // "On the line" for the finite cores: h < 1e-12 |r0|, far below any physical distance.
        let on_line = 1e-24 * r0_sq * r0_sq;
        match self {
            Core::CutOff { radius } => (radius * radius * r0_sq, 0.0, 0.0),
            Core::Vatistas { radius } => {
                let d = radius * radius * r0_sq;
                (on_line, 0.0, d * d)
            }
            Core::Smoothed { radius } => (on_line, radius * radius * r0_sq, 0.0),
        }
    }
}

/// Velocity induced at `p` by the segment `a`→`b` of unit circulation (Γ = 1), K&P eq. 10.115 with
/// the regularisation `core`. The scalar reference for the batched kernels.
#[inline]
pub fn segment_velocity(p: [f64; 3], a: [f64; 3], b: [f64; 3], core: Core) -> [f64; 3] {
    let r0 = sub(b, a);
    let r0_sq = dot(r0, r0);
    let (threshold, sigma, core4) = core.constants(r0_sq);
    kernel_scalar(p, a, r0, INV_FOUR_PI, threshold, sigma, core4)
}

/// [`kernel_scalar`] with the segment's constants as stored in a [`SegmentSet`].
#[inline(always)]
pub(crate) fn kernel_packed(p: [f64; 3], s: &[f64; 12]) -> [f64; 3] {
    kernel_scalar(
        p,
        [s[0], s[1], s[2]],
        [s[3], s[4], s[5]],
        s[6],
        s[7],
        s[8],
        s[9],
    )
}

#[inline(always)]
fn kernel_scalar(
    p: [f64; 3],
    a: [f64; 3],
    r0: [f64; 3],
    g: f64,
    threshold: f64,
    sigma: f64,
    core4: f64,
) -> [f64; 3] {
    let r1 = sub(p, a);
    let r2 = sub(r1, r0);
    let c = cross(r1, r2);
    let c2 = dot(c, c);
    if c2.is_nan() || c2 <= threshold {
        return [0.0; 3];
    }
    let n1 = dot(r1, r1).sqrt();
    let n2 = dot(r2, r2).sqrt();
    let cs = c2 + sigma;
    let f = 1.0 / (cs * cs + core4).sqrt();
    let k = g * f * (dot(r0, r1) / n1 - dot(r0, r2) / n2);
    [k * c[0], k * c[1], k * c[2]]
}

/// Straight vortex segments with their circulations and cores, laid out for the batched kernels:
/// 12 numbers per segment `[ax ay az r0x r0y r0z Γ/4π ε²|r0|² σ²|r0|² δ⁴|r0|⁴ |r0|² chained]`
/// (r0 = b − a; the kernels form r2 = r1 − r0).
/// Zero-length segments (collapsed ring edges at a pointed tip) are dropped on insertion.
///
/// **Chains.** `chained` is 1 when the segment starts exactly (bit for bit) where the segment
/// pushed before it ends, as along a wake column or a spanwise row of ring edges pushed in order:
/// the lane-generic kernels then take the distance |P − A| of the shared point from the previous
/// pair instead of a fresh square root (one `sqrt` of the three root/division operations per
/// pair). The AVX-512 and portable kernels ignore the mark.
#[derive(Debug, Clone, Default)]
pub struct SegmentSet {
    data: Vec<[f64; 12]>,
    /// End point of the segment pushed last (None after `clear` or a `push_indexed`).
    last_end: Option<[f64; 3]>,
}

impl SegmentSet {
    pub fn new() -> Self {
        Self {
            data: Vec::new(),
            last_end: None,
        }
    }

    pub fn with_capacity(n: usize) -> Self {
        Self {
            data: Vec::with_capacity(n),
            last_end: None,
        }
    }

    /// Add the segment `a`→`b` of circulation `strength` (m²/s).
    #[inline]
    pub fn push(&mut self, a: [f64; 3], b: [f64; 3], strength: f64, core: Core) {
        let r0 = sub(b, a);
        let r0_sq = dot(r0, r0);
        if r0_sq.is_nan() || r0_sq <= 0.0 {
            return;
        }
        let mut s = segment_constants(a, b, strength, core);
        if self.last_end == Some(a) {
            s[11] = 1.0;
        }
        self.data.push(s);
        self.last_end = Some(b);
    }

    /// Add `a`→`b` even when it has zero length (it then induces exactly zero): for kernels whose
    /// output is indexed by segment ([`normal_wash`]).
    #[inline]
    pub fn push_indexed(&mut self, a: [f64; 3], b: [f64; 3], strength: f64, core: Core) {
        self.data.push(segment_constants(a, b, strength, core));
        self.last_end = None;
    }

    /// Add `a`→`b` and, when `mirror_y0`, its image across y = 0 (reflected end points, reversed
    /// direction, same circulation: the image of a vortex in a symmetry plane).
    #[inline]
    pub fn push_mirrored(
        &mut self,
        a: [f64; 3],
        b: [f64; 3],
        strength: f64,
        core: Core,
        mirror_y0: bool,
    ) {
        self.push(a, b, strength, core);
        if mirror_y0 {
            self.push(reflect_y(b), reflect_y(a), strength, core);
        }
    }

    pub fn len(&self) -> usize {
        self.data.len()
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    pub fn clear(&mut self) {
        self.data.clear();
        self.last_end = None;
    }

    /// Segments marked as continuing the one before them (see the type's documentation).
    pub fn chained(&self) -> usize {
        self.data.iter().filter(|s| s[11] != 0.0).count()
    }

    /// The same segments with every chain mark cleared: the kernels then compute both end
    /// distances of every pair (tests and benchmarks of the shared distance).
    pub fn unchained(&self) -> Self {
        let mut data = self.data.clone();
        data.iter_mut().for_each(|s| s[11] = 0.0);
        Self {
            data,
            last_end: None,
        }
    }

    pub(crate) fn raw(&self) -> &[[f64; 12]] {
        &self.data
    }
}

/// Fewest chained segments [`SegmentSet::straight_runs`] turns into one [`StraightRun`].
const MIN_RUN: usize = 4;

/// Largest distance of a run's points from its line, relative to their distance from its origin,
/// for the run to count as straight: 1e-13, far above the ≈ 1e-16 that rounding leaves on the
/// points of a wake convected along a straight line, far below anything a curved wake has.
const STRAIGHT_TOLERANCE: f64 = 1e-13;

/// Chained segments of one core on one straight line (a prescribed wake's column or row, a flat
/// wing's ring edges): points `a + s_k t` (s_0 = 0 < s_1 < … < s_n), segment k from point k to
/// k + 1 with circulation Γ_k. With P − a = along·t + w (w ⊥ t, h = |w|) and σ_k = s_k − along,
/// K&P eq. 10.115 for segment k reduces to `Γ_k/(4π) (t × w)/D(h) (c_{k+1} − c_k)`,
/// c_k = σ_k / sqrt(σ_k² + h²) (r1 × r2 = L t × w, r0·r1 = −L σ_k), and the run's sum telescopes:
///
/// ```text
///     u = (t × w)/D(h) · Σ_k ΔΓ_k c_k,     ΔΓ_k = (Γ_{k−1} − Γ_k)/(4π),   Γ_{−1} = Γ_n = 0
/// ```
///
/// one root and one division per point instead of per segment and no cross product per pair.
/// The core's factor is the same for every segment of the line (|c|² = L² h²): D = h² (cut-off),
/// h² + r_c² (smoothed), sqrt(h⁴ + δ⁴) (Vatistas). So is the cut-off's mask (zero within ε of the
/// line: |c|² ≤ ε²|r0|² ⟺ h ≤ ε); the finite cores' "on the line" mask (h ≤ 1e-12 L_k) is taken at
/// the run's longest segment, where their velocity is below 1e-12 L/r_c of its scale.
#[derive(Debug, Clone, Default)]
pub(crate) struct StraightRun {
    pub(crate) a: [f64; 3],
    pub(crate) t: [f64; 3],
    /// The mask on h²: ε², the cut-off radius squared; 1e-24 L_max² for the finite cores.
    pub(crate) radius_sq: f64,
    /// r_c² of a smoothed core (D = h² + r_c²), else 0.
    pub(crate) smoothing_sq: f64,
    /// δ⁴ of a Vatistas core (D = sqrt(h⁴ + δ⁴)), else 0.
    pub(crate) core4: f64,
    /// s_k, the points' positions along the line.
    pub(crate) s: Vec<f64>,
    /// ΔΓ_k/(4π) at each point.
    pub(crate) dg: Vec<f64>,
}

impl SegmentSet {
    /// Split the set into maximal straight runs of at least [`MIN_RUN`] chained segments of one
    /// core ([`StraightRun`]) and the other segments (chain marks kept, except on a segment whose
    /// predecessor went into a run).
    pub(crate) fn straight_runs(&self) -> (Vec<StraightRun>, Vec<[f64; 12]>) {
        let data = &self.data;
        let mut runs = Vec::new();
        let mut rest = Vec::with_capacity(data.len());
        let mut i = 0;
        let mut after_run = false;
        while i < data.len() {
            let first = &data[i];
            let mut end = i + 1;
            if let Some((kind, c0)) = run_core(first) {
                let a = [first[0], first[1], first[2]];
                let t0 = scale([first[3], first[4], first[5]], 1.0 / first[10].sqrt());
                while end < data.len() {
                    let s = &data[end];
                    let same_core =
                        run_core(s).is_some_and(|(k, c)| k == kind && (c - c0).abs() <= 1e-9 * c0);
                    if s[11] == 0.0 || !same_core {
                        break;
                    }
                    let d = sub([s[0] + s[3], s[1] + s[4], s[2] + s[5]], a);
                    let along = dot(d, t0);
                    let perp = sub(d, scale(t0, along));
                    let forward = dot([s[3], s[4], s[5]], t0) > 0.0;
                    let tol = STRAIGHT_TOLERANCE * along;
                    if !(forward && dot(perp, perp) <= tol * tol) {
                        break;
                    }
                    end += 1;
                }
            }
            if end - i >= MIN_RUN {
                runs.push(StraightRun::new(&data[i..end]));
                after_run = true;
            } else {
                for s in &data[i..end] {
                    let mut s = *s;
                    if after_run {
                        s[11] = 0.0;
                        after_run = false;
                    }
                    rest.push(s);
                }
            }
            i = end;
        }
        (runs, rest)
    }
}

/// The core of a segment as [`SegmentSet::straight_runs`] matches it: (0, ε²) cut-off, (1, r_c²)
/// smoothed, (2, δ⁴) Vatistas, per unit length (from the stored constants); None for a zero-length
/// segment.
fn run_core(s: &[f64; 12]) -> Option<(u8, f64)> {
    let r0_sq = s[10];
    // (NaN compares false)
    if r0_sq.is_nan() || r0_sq <= 0.0 {
        return None;
    }
    match (s[8] != 0.0, s[9] != 0.0) {
        (false, false) => Some((0, s[7] / r0_sq)),
        (true, false) => Some((1, s[8] / r0_sq)),
        (false, true) => Some((2, s[9] / (r0_sq * r0_sq))),
        (true, true) => None,
    }
}

impl StraightRun {
    /// The run of the chained, collinear segments `segs` of one core (see
    /// [`SegmentSet::straight_runs`]).
    fn new(segs: &[[f64; 12]]) -> Self {
        let first = &segs[0];
        let last = &segs[segs.len() - 1];
        let a = [first[0], first[1], first[2]];
        let b = [last[0] + last[3], last[1] + last[4], last[2] + last[5]];
        let chord = sub(b, a);
        let t = scale(chord, 1.0 / norm(chord));
        let mut s = Vec::with_capacity(segs.len() + 1);
        let mut dg = Vec::with_capacity(segs.len() + 1);
        let mut previous = 0.0;
        for seg in segs {
            s.push(dot(sub([seg[0], seg[1], seg[2]], a), t));
            dg.push(previous - seg[6]);
            previous = seg[6];
        }
        s.push(dot(chord, t));
        dg.push(previous);
        let (kind, constant) = run_core(first).unwrap_or((0, 0.0));
        let (radius_sq, smoothing_sq, core4) = match kind {
            0 => (constant, 0.0, 0.0),
            // the finite cores' on-line mask ε²|r0|² = 1e-24 |r0|⁴, at the longest segment
            k => {
                let mask = segs.iter().map(|g| g[7] / g[10]).fold(0.0, f64::max);
                if k == 1 {
                    (mask, constant, 0.0)
                } else {
                    (mask, 0.0, constant)
                }
            }
        };
        Self {
            a,
            t,
            radius_sq,
            smoothing_sq,
            core4,
            s,
            dg,
        }
    }
}

/// The 12 kernel constants of the segment `a`→`b` (see [`SegmentSet`]). A zero-length segment gets
/// a zero mask threshold and |c|² = 0, so every kernel returns exactly zero for it.
#[inline]
pub(crate) fn segment_constants(a: [f64; 3], b: [f64; 3], strength: f64, core: Core) -> [f64; 12] {
    let r0 = sub(b, a);
    let r0_sq = dot(r0, r0);
    let (threshold, sigma, core4) = core.constants(r0_sq);
    [
        a[0],
        a[1],
        a[2],
        r0[0],
        r0[1],
        r0[2],
        strength * INV_FOUR_PI,
        threshold,
        sigma,
        core4,
        r0_sq,
        0.0,
    ]
}

/// Normal wash of each segment at each target: `out[i * ns + j] = (u_j(p_i) · n_i)`, the velocity of
/// segment j (with its stored strength) at target i along that target's normal, for all
/// `ns = segments.len()` segments. The per-pair kernel of the influence matrix (K&P eq. 12.24):
/// one column per segment, not summed. Runs on the calling thread (callers parallelise over
/// blocks of targets) with the build `path` (the portable one when this CPU lacks it).
pub fn normal_wash(
    path: KernelPath,
    targets: &[[f64; 3]],
    normals: &[[f64; 3]],
    segments: &SegmentSet,
    out: &mut [f64],
) {
    let ns = segments.len();
    let nt = targets.len().min(normals.len());
    assert!(out.len() >= nt * ns, "normal_wash: output too short");
    let (targets, normals, segs) = (&targets[..nt], &normals[..nt], segments.raw());
    match path.or_portable() {
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx512 => {
            // SAFETY: or_portable() returned Avx512, so this CPU has AVX-512F.
            unsafe { avx512::normal_wash_chunk(targets, normals, segs, out) }
        }
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx2 => {
            if let Some(simd) = pulp::x86::V3::try_new() {
                simd.vectorize(lanes::NormalWash {
                    simd,
                    targets,
                    normals,
                    segs,
                    out,
                });
            } else {
                portable_normal_wash(targets, normals, segs, out);
            }
        }
        #[cfg(target_arch = "aarch64")]
        KernelPath::Neon => {
            if let Some(simd) = pulp::aarch64::Neon::try_new() {
                simd.vectorize(lanes::NormalWash {
                    simd,
                    targets,
                    normals,
                    segs,
                    out,
                });
            } else {
                portable_normal_wash(targets, normals, segs, out);
            }
        }
        _ => portable_normal_wash(targets, normals, segs, out),
    }
}

/// The reference normal wash: one pair at a time, `sqrt` and `/`.
fn portable_normal_wash(
    targets: &[[f64; 3]],
    normals: &[[f64; 3]],
    segs: &[[f64; 12]],
    out: &mut [f64],
) {
    let ns = segs.len();
    for (i, (p, nv)) in targets.iter().zip(normals).enumerate() {
        let row = &mut out[i * ns..(i + 1) * ns];
        for (o, s) in row.iter_mut().zip(segs) {
            let v = kernel_packed(*p, s);
            *o = dot(v, *nv);
        }
    }
}

/// The build the kernels run by default: [`kernel_dispatch::active`] (the widest this CPU has,
/// unless `COROFSI_KERNELS` forces another).
pub fn default_path() -> KernelPath {
    kernel_dispatch::active_or_portable()
}

/// True when the explicit AVX-512 kernel can run on this CPU.
pub fn avx512_available() -> bool {
    KernelPath::Avx512.is_available()
}

/// Targets per rayon task (a multiple of the 16 lanes of the AVX-512 kernel).
const CHUNK: usize = 32;

/// Sum of the velocities induced by all `segments` at each target, written to `out`
/// (overwritten; `out.len() == targets.len()`), with the build [`default_path`] chose.
pub fn induced_velocities(targets: &[[f64; 3]], segments: &SegmentSet, out: &mut [[f64; 3]]) {
    induced_velocities_with(default_path(), targets, segments, out)
}

/// [`induced_velocities`] with an explicit build (tests and benchmarks; the portable one when this
/// CPU lacks `path`).
pub fn induced_velocities_with(
    path: KernelPath,
    targets: &[[f64; 3]],
    segments: &SegmentSet,
    out: &mut [[f64; 3]],
) {
    let n = targets.len().min(out.len());
    let path = path.or_portable();
    // The lane builds sum straight runs of segments as lines (one root and one division per
    // point, [`StraightRun`]); the portable and AVX-512 builds sum every segment.
    let (runs, rest) = match path {
        KernelPath::Avx2 | KernelPath::Neon => segments.straight_runs(),
        _ => (Vec::new(), Vec::new()),
    };
    let lane_segs: &[[f64; 12]] = &rest;
    let segs = segments.raw();
    out[..n]
        .par_chunks_mut(CHUNK)
        .zip(targets[..n].par_chunks(CHUNK))
        .for_each(|(o, t)| match path {
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => {
                // SAFETY: or_portable() returned Avx512, so this CPU has AVX-512F.
                unsafe { avx512::induced_chunk(t, segs, o) }
            }
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => match pulp::x86::V3::try_new() {
                Some(simd) => simd.vectorize(lanes::Induced {
                    simd,
                    targets: t,
                    segs: lane_segs,
                    runs: &runs,
                    out: o,
                }),
                None => portable_chunk(t, segs, o),
            },
            #[cfg(target_arch = "aarch64")]
            KernelPath::Neon => match pulp::aarch64::Neon::try_new() {
                Some(simd) => simd.vectorize(lanes::Induced {
                    simd,
                    targets: t,
                    segs: lane_segs,
                    runs: &runs,
                    out: o,
                }),
                None => portable_chunk(t, segs, o),
            },
            _ => portable_chunk(t, segs, o),
        });
}

/// Portable kernel: one target at a time, segments inner, `sqrt` and `/` (the reference build).
fn portable_chunk(targets: &[[f64; 3]], segs: &[[f64; 12]], out: &mut [[f64; 3]]) {
    for (o, p) in out.iter_mut().zip(targets) {
        let mut u = [0.0; 3];
        for s in segs {
            let v = kernel_packed(*p, s);
            u[0] += v[0];
            u[1] += v[1];
            u[2] += v[2];
        }
        *o = u;
    }
}

pub mod lanes {
    //! One kernel source for every lane width that [`pulp`] dispatches to: x86-64 V3 (AVX2 + FMA,
    //! 4 f64 lanes) and aarch64 NEON (2 lanes). Targets sit in the lanes, each segment's constants
    //! are broadcast. The summed velocity runs one target register at a time over stages of 32
    //! segments in two passes (`staged`): geometry and roots, then divisions and sums; a segment
    //! marked as chained ([`super::SegmentSet`]) takes |r1| from the previous pair's |r2|.
    //!
    //! The law is K&P eq. 10.115 rearranged to two square roots and one division per pair:
    //!
    //! ```text
    //!     c = r0 × r1 (= r1 × r2),   r0·r2 = r0·r1 − |r0|²   (|r0|² stored with the segment)
    //!     k = Γ/(4π) · (r0·r1 |r2| − r0·r2 |r1|) / (|r1| |r2| · D)
    //!     D = |c|² + σ²|r0|²                       (cut-off and smoothed cores, δ = 0)
    //!     D = sqrt((|c|² + σ²|r0|²)² + δ⁴|r0|⁴)     (Vatistas)
    //! ```
    //!
    //! (the portable build's `f · (r0·r1/|r1| − r0·r2/|r2|)` with `f = 1/sqrt(D²)`: equal up to
    //! round-off). A tile of segments whose δ are all zero runs the variant without the third
    //! root, and one of cut-off and Vatistas cores only the variant without the smoothing add. Why
    //! plain `sqrt` and `/` here and estimates in the AVX-512 build: on AMD Zen 3 (a `vsqrtpd`
    //! every ≈ 9 cycles, a `vdivpd` every ≈ 4.7, on one shared unit) an unchained pair is at that
    //! unit's rate, yet replacing its start root by `vrsqrtps` + three Newton steps measured 1.6×
    //! slower (the estimate's chain is long again), and combining two pairs' divisions measured no
    //! faster (benches/README, "staged kernel").
    //!
    //! Same mask as the portable build: a pair with `|c|² ≤ ε²|r0|²` (or NaN) contributes exactly
    //! zero.
    use pulp::{NullaryFnOnce, Simd};

    /// Segments per tile: 1024 × 96 B = 96 KiB, resident in L2 while every block passes over it.
    const TILE: usize = 1024;

    /// Per-lane coordinates of `targets` (then of `extra`), padded with the last target up to a
    /// multiple of `width`.
    fn soa(targets: &[[f64; 3]], width: usize, extra: Option<&[[f64; 3]]>) -> Vec<Vec<f64>> {
        let n = targets.len().div_ceil(width).max(1) * width;
        let ncomp = if extra.is_some() { 6 } else { 3 };
        let mut v = vec![vec![0.0; n]; ncomp];
        for k in 0..n {
            let i = k.min(targets.len().saturating_sub(1));
            for d in 0..3 {
                v[d][k] = targets.get(i).map_or(0.0, |t| t[d]);
                if let Some(e) = extra {
                    v[3 + d][k] = e.get(i).map_or(0.0, |t| t[d]);
                }
            }
        }
        v
    }

    /// `a · b` per lane.
    #[inline(always)]
    fn dot3<S: Simd>(simd: S, a: [S::f64s; 3], b: [S::f64s; 3]) -> S::f64s {
        simd.mul_add_f64s(
            a[2],
            b[2],
            simd.mul_add_f64s(a[1], b[1], simd.mul_f64s(a[0], b[0])),
        )
    }

    /// The geometry of one pair that every kernel here needs before its roots (segment `s` against
    /// the targets in the lanes of `p`).
    struct PairGeometry<S: Simd> {
        /// `r1 = P − A`, `r2 = r1 − r0 = P − B`.
        r1: [S::f64s; 3],
        r2: [S::f64s; 3],
        /// `c = r0 × r1 (= r1 × r2)` and `|c|²`.
        c: [S::f64s; 3],
        c2: S::f64s,
        /// `r0·r1` and `r0·r2 = r0·r1 − |r0|²` (|r0|² stored with the segment).
        d1: S::f64s,
        d2: S::f64s,
    }

    #[inline(always)]
    fn pair_geometry<S: Simd>(simd: S, p: [S::f64s; 3], s: &[f64; 12]) -> PairGeometry<S> {
        let sp = |v: f64| simd.splat_f64s(v);
        let r1 = [
            simd.sub_f64s(p[0], sp(s[0])),
            simd.sub_f64s(p[1], sp(s[1])),
            simd.sub_f64s(p[2], sp(s[2])),
        ];
        let r0 = [sp(s[3]), sp(s[4]), sp(s[5])];
        let r2 = [
            simd.sub_f64s(r1[0], r0[0]),
            simd.sub_f64s(r1[1], r0[1]),
            simd.sub_f64s(r1[2], r0[2]),
        ];
        let c = [
            simd.negate_mul_add_f64s(r0[2], r1[1], simd.mul_f64s(r0[1], r1[2])),
            simd.negate_mul_add_f64s(r0[0], r1[2], simd.mul_f64s(r0[2], r1[0])),
            simd.negate_mul_add_f64s(r0[1], r1[0], simd.mul_f64s(r0[0], r1[1])),
        ];
        let c2 = dot3(simd, c, c);
        let d1 = dot3(simd, r0, r1);
        let d2 = simd.sub_f64s(d1, sp(s[10]));
        PairGeometry {
            r1,
            r2,
            c,
            c2,
            d1,
            d2,
        }
    }

    /// One pair (segment `s` against the targets in the lanes of `p`): `(k, c)` with the velocity
    /// increment `k · c` per lane. `VATISTAS` selects the denominator with the third square root.
    #[inline(always)]
    fn pair<S: Simd, const VATISTAS: bool>(
        simd: S,
        p: [S::f64s; 3],
        s: &[f64; 12],
    ) -> (S::f64s, [S::f64s; 3]) {
        let (k, c, _) = pair_chain::<S, VATISTAS, false>(simd, p, s, simd.splat_f64s(0.0));
        (k, c)
    }

    /// [`pair`], also returning |r2| (= |P − B|); with `CHAINED` it takes |r1| = `n1_prev`, the
    /// previous pair's |r2| (the segment starts where the previous one ends), instead of a root.
    #[inline(always)]
    fn pair_chain<S: Simd, const VATISTAS: bool, const CHAINED: bool>(
        simd: S,
        p: [S::f64s; 3],
        s: &[f64; 12],
        n1_prev: S::f64s,
    ) -> (S::f64s, [S::f64s; 3], S::f64s) {
        let sp = |v: f64| simd.splat_f64s(v);
        let g = pair_geometry(simd, p, s);
        let (c, c2, d1, d2) = (g.c, g.c2, g.d1, g.d2);
        let n1 = if CHAINED {
            n1_prev
        } else {
            simd.sqrt_f64s(dot3(simd, g.r1, g.r1))
        };
        let n2 = simd.sqrt_f64s(dot3(simd, g.r2, g.r2));
        let num = simd.negate_mul_add_f64s(d2, n1, simd.mul_f64s(d1, n2));
        let den = simd.mul_f64s(n1, n2);
        let cs = simd.add_f64s(c2, sp(s[8]));
        let d = if VATISTAS {
            simd.sqrt_f64s(simd.mul_add_f64s(cs, cs, sp(s[9])))
        } else {
            cs
        };
        let k = simd.div_f64s(simd.mul_f64s(sp(s[6]), num), simd.mul_f64s(den, d));
        let mask = simd.greater_than_f64s(c2, sp(s[7]));
        (simd.select_f64s(mask, k, sp(0.0)), c, n2)
    }

    /// Segments per stage of [`staged`]: 32 × 8 registers (8 KiB with AVX2's 4 lanes) stay in L1.
    const STAGE: usize = 32;

    /// Sum over `tile` for the register of targets `p`, in two passes over each [`STAGE`] of
    /// segments so that no instruction waits long on a square root or a division:
    /// - pass 1, per segment: c = r0 × r1, the dot products, the end distances |r1|, |r2| (|r1|
    ///   taken from the previous segment's |r2| when this one is marked as continuing it) and the
    ///   core factor D (0 where the pair is masked), stored;
    /// - pass 2, per segment: `k = Γ/(4π) (r0·r1 |r2| − r0·r2 |r1|) / (|r1| |r2| D)` and `u += k c`.
    ///
    /// In one pass the pair's chain (two roots, then the division, then the sum; ≈ 60 cycles on
    /// Zen 3) filled the out-of-order window with instructions waiting on it, and the kernel ran
    /// at a third of the divide unit's rate; split, each pass's iterations are independent and
    /// short (benches/README, "staged kernel").
    #[inline(always)]
    fn staged<S: Simd, const VATISTAS: bool, const SMOOTHED: bool>(
        simd: S,
        p: [S::f64s; 3],
        tile: &[[f64; 12]],
        acc: &mut [S::f64s; 3],
    ) {
        let zero = simd.splat_f64s(0.0);
        let mut u = *acc;
        // [c_x, c_y, c_z, r0·r1, r0·r2, |r1|, |r2|, D] per segment of the stage.
        let mut buf = [[zero; 8]; STAGE];
        // |P − B| of the segment before the stage (for a first segment that continues it).
        let mut n_end = zero;
        let mut first = true;
        for stage in tile.chunks(STAGE) {
            let sp = |v: f64| simd.splat_f64s(v);
            for (b, s) in buf.iter_mut().zip(stage) {
                // A segment continuing the previous one: |r1| is that one's |r2|. (r1 itself is
                // formed afresh: carried as r1 − r0 along a chain its round-off would grow.)
                let chained = !first && s[11] != 0.0;
                first = false;
                let g = pair_geometry(simd, p, s);
                let (c, c2, d1, d2) = (g.c, g.c2, g.d1, g.d2);
                let n2 = simd.sqrt_f64s(dot3(simd, g.r2, g.r2));
                let n1 = if chained {
                    n_end
                } else {
                    simd.sqrt_f64s(dot3(simd, g.r1, g.r1))
                };
                n_end = n2;
                let cs = if SMOOTHED {
                    simd.add_f64s(c2, sp(s[8]))
                } else {
                    c2
                };
                let d = if VATISTAS {
                    simd.sqrt_f64s(simd.mul_add_f64s(cs, cs, sp(s[9])))
                } else {
                    cs
                };
                // D > 0 wherever the pair counts (c² > ε²|r0|² ≥ 0), 0 where it is masked.
                let mask = simd.greater_than_f64s(c2, sp(s[7]));
                *b = [
                    c[0],
                    c[1],
                    c[2],
                    d1,
                    d2,
                    n1,
                    n2,
                    simd.select_f64s(mask, d, zero),
                ];
            }
            for (b, s) in buf.iter().zip(stage) {
                let [cx, cy, cz, d1, d2, n1, n2, d] = *b;
                let num = simd.negate_mul_add_f64s(d2, n1, simd.mul_f64s(d1, n2));
                let den = simd.mul_f64s(simd.mul_f64s(n1, n2), d);
                let k = simd.div_f64s(simd.mul_f64s(sp(s[6]), num), den);
                let k = simd.select_f64s(simd.greater_than_f64s(d, zero), k, zero);
                u[0] = simd.mul_add_f64s(k, cx, u[0]);
                u[1] = simd.mul_add_f64s(k, cy, u[1]);
                u[2] = simd.mul_add_f64s(k, cz, u[2]);
            }
        }
        *acc = u;
    }

    /// The velocity of a [`super::StraightRun`] at the targets in the lanes of `p`, added to
    /// `acc`: one root and one division per point of the run (two sums, alternate points).
    #[inline(always)]
    fn straight_run<S: Simd>(
        simd: S,
        p: [S::f64s; 3],
        run: &super::StraightRun,
        acc: &mut [S::f64s; 3],
    ) {
        let sp = |v: f64| simd.splat_f64s(v);
        let zero = sp(0.0);
        let t = [sp(run.t[0]), sp(run.t[1]), sp(run.t[2])];
        let q = [
            simd.sub_f64s(p[0], sp(run.a[0])),
            simd.sub_f64s(p[1], sp(run.a[1])),
            simd.sub_f64s(p[2], sp(run.a[2])),
        ];
        let along = dot3(simd, q, t);
        let w = [
            simd.negate_mul_add_f64s(along, t[0], q[0]),
            simd.negate_mul_add_f64s(along, t[1], q[1]),
            simd.negate_mul_add_f64s(along, t[2], q[2]),
        ];
        let h2 = dot3(simd, w, w);
        let term = |sk: f64, gk: f64, sum: S::f64s| {
            let sigma = simd.sub_f64s(sp(sk), along);
            let r = simd.sqrt_f64s(simd.mul_add_f64s(sigma, sigma, h2));
            simd.mul_add_f64s(sp(gk), simd.div_f64s(sigma, r), sum)
        };
        let (mut s0, mut s1) = (zero, zero);
        let mut pairs = run.s.chunks_exact(2).zip(run.dg.chunks_exact(2));
        for (sk, gk) in pairs.by_ref() {
            s0 = term(sk[0], gk[0], s0);
            s1 = term(sk[1], gk[1], s1);
        }
        if run.s.len() % 2 == 1 {
            let k = run.s.len() - 1;
            s0 = term(run.s[k], run.dg[k], s0);
        }
        // (t × w) Σ / D(h), zero within the cut-off (h² ≤ ε²; also where h² is NaN).
        let den = if run.core4 != 0.0 {
            simd.sqrt_f64s(simd.mul_add_f64s(h2, h2, sp(run.core4)))
        } else if run.smoothing_sq != 0.0 {
            simd.add_f64s(h2, sp(run.smoothing_sq))
        } else {
            h2
        };
        let k = simd.div_f64s(simd.add_f64s(s0, s1), den);
        let k = simd.select_f64s(simd.greater_than_f64s(h2, sp(run.radius_sq)), k, zero);
        let tw = [
            simd.negate_mul_add_f64s(t[2], w[1], simd.mul_f64s(t[1], w[2])),
            simd.negate_mul_add_f64s(t[0], w[2], simd.mul_f64s(t[2], w[0])),
            simd.negate_mul_add_f64s(t[1], w[0], simd.mul_f64s(t[0], w[1])),
        ];
        for d in 0..3 {
            acc[d] = simd.mul_add_f64s(k, tw[d], acc[d]);
        }
    }

    /// [`super::induced_velocities`] on one chunk of targets (run under `S`'s features by
    /// `S::vectorize`, so that pulp's lane operations compile to that CPU's instructions).
    pub struct Induced<'a, S> {
        pub simd: S,
        pub targets: &'a [[f64; 3]],
        pub segs: &'a [[f64; 12]],
        /// Straight runs taken out of `segs` (their sum is added).
        pub(crate) runs: &'a [super::StraightRun],
        pub out: &'a mut [[f64; 3]],
    }

    impl<S: Simd> NullaryFnOnce for Induced<'_, S> {
        type Output = ();

        #[inline(always)]
        fn call(self) {
            let simd = self.simd;
            let lanes = S::F64_LANES;
            let coords = soa(self.targets, 2 * lanes, None);
            let p: [&[S::f64s]; 3] = std::array::from_fn(|d| S::as_simd_f64s(&coords[d]).0);
            let zero = simd.splat_f64s(0.0);
            // An even number of target registers (soa pads to 2 × lanes).
            let mut acc = vec![[[zero; 3]; 2]; p[0].len() / 2];
            for tile in self.segs.chunks(TILE) {
                let vatistas = tile.iter().any(|s| s[9] != 0.0);
                let smoothed = tile.iter().any(|s| s[8] != 0.0);
                for (g, a) in acc.iter_mut().enumerate() {
                    for (b, u) in a.iter_mut().enumerate() {
                        let pg = [p[0][2 * g + b], p[1][2 * g + b], p[2][2 * g + b]];
                        match (vatistas, smoothed) {
                            (true, true) => staged::<S, true, true>(simd, pg, tile, u),
                            (true, false) => staged::<S, true, false>(simd, pg, tile, u),
                            (false, true) => staged::<S, false, true>(simd, pg, tile, u),
                            (false, false) => staged::<S, false, false>(simd, pg, tile, u),
                        }
                    }
                }
            }
            for (g, a) in acc.iter_mut().enumerate() {
                for (b, u) in a.iter_mut().enumerate() {
                    let pg = [p[0][2 * g + b], p[1][2 * g + b], p[2][2 * g + b]];
                    for run in self.runs {
                        straight_run(simd, pg, run, u);
                    }
                }
            }
            let mut lane = vec![0.0; lanes];
            for (g, a) in acc.iter().flatten().enumerate() {
                for d in 0..3 {
                    simd.partial_store_f64s(&mut lane, a[d]);
                    for l in 0..lanes {
                        if let Some(o) = self.out.get_mut(g * lanes + l) {
                            o[d] = lane[l];
                        }
                    }
                }
            }
        }
    }

    /// [`super::normal_wash`]: the same pair law, each pair's normal component stored.
    pub struct NormalWash<'a, S> {
        pub simd: S,
        pub targets: &'a [[f64; 3]],
        pub normals: &'a [[f64; 3]],
        pub segs: &'a [[f64; 12]],
        pub out: &'a mut [f64],
    }

    impl<S: Simd> NullaryFnOnce for NormalWash<'_, S> {
        type Output = ();

        #[inline(always)]
        fn call(self) {
            let simd = self.simd;
            let lanes = S::F64_LANES;
            let ns = self.segs.len();
            let nt = self.targets.len();
            let coords = soa(self.targets, lanes, Some(self.normals));
            let v: Vec<&[S::f64s]> = coords.iter().map(|c| S::as_simd_f64s(c).0).collect();
            let vatistas = self.segs.iter().any(|s| s[9] != 0.0);
            let mut w = vec![0.0; lanes];
            for r in 0..v[0].len() {
                let p = [v[0][r], v[1][r], v[2][r]];
                let nv = [v[3][r], v[4][r], v[5][r]];
                let cnt = nt.saturating_sub(r * lanes).min(lanes);
                for (j, s) in self.segs.iter().enumerate() {
                    let (k, c) = if vatistas {
                        pair::<S, true>(simd, p, s)
                    } else {
                        pair::<S, false>(simd, p, s)
                    };
                    let cn = simd.mul_add_f64s(
                        c[2],
                        nv[2],
                        simd.mul_add_f64s(c[1], nv[1], simd.mul_f64s(c[0], nv[0])),
                    );
                    simd.partial_store_f64s(&mut w, simd.mul_f64s(k, cn));
                    for l in 0..cnt {
                        self.out[(r * lanes + l) * ns + j] = w[l];
                    }
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub mod avx512 {
    //! The explicit AVX-512F kernel: 8 targets in the lanes, each segment's 12 constants broadcast.
    //! 1/sqrt by `vrsqrt14pd` (|rel. error| < 2⁻¹⁴) plus one fourth-order Newton–Raphson step,
    //! y ← y (1 + e/2 + 3e²/8 + 5e³/16) with e = 1 − x y², which leaves ≈ (35/128) e⁴ < 2⁻⁵⁷.
    use std::arch::x86_64::*;

    const LANES: usize = 16;
    /// Segments per tile: 1024 × 96 B = 96 KiB, resident in L2.
    const TILE: usize = 1024;

    /// Velocities at `targets` (any count; the last partial block is padded) from all `segs`.
    ///
    /// # Safety
    /// The CPU must support AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn induced_chunk(targets: &[[f64; 3]], segs: &[[f64; 12]], out: &mut [[f64; 3]]) {
        let n_blocks = targets.len().div_ceil(LANES);
        let mut pts = vec![[[0.0f64; LANES]; 3]; n_blocks];
        for (b, p) in pts.iter_mut().enumerate() {
            let start = b * LANES;
            let cnt = (targets.len() - start).min(LANES);
            for l in 0..LANES {
                // Pad with the last real target: finite values, results discarded.
                let t = targets[start + l.min(cnt - 1)];
                for d in 0..3 {
                    p[d][l] = t[d];
                }
            }
        }
        // Segments in tiles that stay in L2 while every block of targets passes over them (a long
        // wake's segment list is larger than L2 and would otherwise stream from L3 for each block).
        let mut acc = vec![[[0.0f64; LANES]; 3]; n_blocks];
        for tile in segs.chunks(TILE) {
            for (p, a) in pts.iter().zip(acc.iter_mut()) {
                let u = block(p, tile);
                for d in 0..3 {
                    for l in 0..LANES {
                        a[d][l] += u[d][l];
                    }
                }
            }
        }
        for (b, a) in acc.iter().enumerate() {
            let start = b * LANES;
            let cnt = (targets.len() - start).min(LANES);
            for l in 0..cnt {
                out[start + l] = [a[0][l], a[1][l], a[2][l]];
            }
        }
    }

    /// [`super::normal_wash`] on AVX-512: 8 targets in the lanes, one segment per iteration.
    ///
    /// # Safety
    /// The CPU must support AVX-512F; `out.len() >= targets.len() * segs.len()`,
    /// `normals.len() == targets.len()`.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn normal_wash_chunk(
        targets: &[[f64; 3]],
        normals: &[[f64; 3]],
        segs: &[[f64; 12]],
        out: &mut [f64],
    ) {
        const L: usize = 8;
        let ns = segs.len();
        let one = _mm512_set1_pd(1.0);
        let c516 = _mm512_set1_pd(5.0 / 16.0);
        let c38 = _mm512_set1_pd(3.0 / 8.0);
        let half = _mm512_set1_pd(0.5);
        let mut lane = [[0.0f64; L]; 6];
        let mut w = [0.0f64; L];
        for start in (0..targets.len()).step_by(L) {
            let cnt = (targets.len() - start).min(L);
            for l in 0..L {
                let k = start + l.min(cnt - 1);
                for d in 0..3 {
                    lane[d][l] = targets[k][d];
                    lane[3 + d][l] = normals[k][d];
                }
            }
            // SAFETY: unaligned loads/stores of 8 f64 from/to arrays of 8; the output index
            // (start + l) * ns + j < targets.len() * ns <= out.len() (caller's contract).
            unsafe {
                let ld = |a: &[f64; L]| _mm512_loadu_pd(a.as_ptr());
                let (px, py, pz) = (ld(&lane[0]), ld(&lane[1]), ld(&lane[2]));
                let (nx, ny, nz) = (ld(&lane[3]), ld(&lane[4]), ld(&lane[5]));
                for (j, s) in segs.iter().enumerate() {
                    let (k, cx, cy, cz) = pair(px, py, pz, s, one, c516, c38, half);
                    let cn =
                        _mm512_fmadd_pd(cz, nz, _mm512_fmadd_pd(cy, ny, _mm512_mul_pd(cx, nx)));
                    _mm512_storeu_pd(w.as_mut_ptr(), _mm512_mul_pd(k, cn));
                    for (l, wl) in w.iter().enumerate().take(cnt) {
                        *out.get_unchecked_mut((start + l) * ns + j) = *wl;
                    }
                }
            }
        }
    }

    /// One segment against 8 targets: returns the velocity increment (per lane) to accumulate.
    #[inline(always)]
    fn pair(
        px: __m512d,
        py: __m512d,
        pz: __m512d,
        s: &[f64; 12],
        one: __m512d,
        c516: __m512d,
        c38: __m512d,
        half: __m512d,
    ) -> (__m512d, __m512d, __m512d, __m512d) {
        // SAFETY (of the intrinsics): only called from `block`, which enables avx512f.
        unsafe {
            let rsqrt_full = |x: __m512d| {
                let y = _mm512_rsqrt14_pd(x);
                let e = _mm512_fnmadd_pd(_mm512_mul_pd(x, y), y, one);
                let p = _mm512_fmadd_pd(e, c516, c38);
                let p = _mm512_fmadd_pd(p, e, half);
                let q = _mm512_mul_pd(y, e);
                _mm512_fmadd_pd(q, p, y)
            };
            let r1x = _mm512_sub_pd(px, _mm512_set1_pd(s[0]));
            let r1y = _mm512_sub_pd(py, _mm512_set1_pd(s[1]));
            let r1z = _mm512_sub_pd(pz, _mm512_set1_pd(s[2]));
            let r0x = _mm512_set1_pd(s[3]);
            let r0y = _mm512_set1_pd(s[4]);
            let r0z = _mm512_set1_pd(s[5]);
            let r2x = _mm512_sub_pd(r1x, r0x);
            let r2y = _mm512_sub_pd(r1y, r0y);
            let r2z = _mm512_sub_pd(r1z, r0z);
            // c = r1 × r2
            let cx = _mm512_fmsub_pd(r1y, r2z, _mm512_mul_pd(r1z, r2y));
            let cy = _mm512_fmsub_pd(r1z, r2x, _mm512_mul_pd(r1x, r2z));
            let cz = _mm512_fmsub_pd(r1x, r2y, _mm512_mul_pd(r1y, r2x));
            let c2 = _mm512_fmadd_pd(cz, cz, _mm512_fmadd_pd(cy, cy, _mm512_mul_pd(cx, cx)));
            let n1 = _mm512_fmadd_pd(r1z, r1z, _mm512_fmadd_pd(r1y, r1y, _mm512_mul_pd(r1x, r1x)));
            let n2 = _mm512_fmadd_pd(r2z, r2z, _mm512_fmadd_pd(r2y, r2y, _mm512_mul_pd(r2x, r2x)));
            let d1 = _mm512_fmadd_pd(r0z, r1z, _mm512_fmadd_pd(r0y, r1y, _mm512_mul_pd(r0x, r1x)));
            let d2 = _mm512_fmadd_pd(r0z, r2z, _mm512_fmadd_pd(r0y, r2y, _mm512_mul_pd(r0x, r2x)));
            let inv1 = rsqrt_full(n1);
            let inv2 = rsqrt_full(n2);
            let cs = _mm512_add_pd(c2, _mm512_set1_pd(s[8]));
            let f = rsqrt_full(_mm512_fmadd_pd(cs, cs, _mm512_set1_pd(s[9])));
            let t = _mm512_fmsub_pd(d1, inv1, _mm512_mul_pd(d2, inv2));
            let mask = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(c2, _mm512_set1_pd(s[7]));
            let k = _mm512_maskz_mul_pd(mask, _mm512_mul_pd(t, f), _mm512_set1_pd(s[6]));
            (k, cx, cy, cz)
        }
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn block(p: &[[f64; LANES]; 3], segs: &[[f64; 12]]) -> [[f64; LANES]; 3] {
        // SAFETY: unaligned loads/stores of 8 f64 at offsets 0 and 8 of arrays of 16.
        unsafe {
            let ld = |a: &[f64; LANES], o: usize| _mm512_loadu_pd(a.as_ptr().add(o));
            let (ax, ay, az) = (ld(&p[0], 0), ld(&p[1], 0), ld(&p[2], 0));
            let (bx, by, bz) = (ld(&p[0], 8), ld(&p[1], 8), ld(&p[2], 8));
            let one = _mm512_set1_pd(1.0);
            let c516 = _mm512_set1_pd(5.0 / 16.0);
            let c38 = _mm512_set1_pd(3.0 / 8.0);
            let half = _mm512_set1_pd(0.5);
            let mut u = [_mm512_setzero_pd(); 6];
            for s in segs {
                let (ka, cxa, cya, cza) = pair(ax, ay, az, s, one, c516, c38, half);
                let (kb, cxb, cyb, czb) = pair(bx, by, bz, s, one, c516, c38, half);
                u[0] = _mm512_fmadd_pd(ka, cxa, u[0]);
                u[1] = _mm512_fmadd_pd(ka, cya, u[1]);
                u[2] = _mm512_fmadd_pd(ka, cza, u[2]);
                u[3] = _mm512_fmadd_pd(kb, cxb, u[3]);
                u[4] = _mm512_fmadd_pd(kb, cyb, u[4]);
                u[5] = _mm512_fmadd_pd(kb, czb, u[5]);
            }
            let mut out = [[0.0f64; LANES]; 3];
            for d in 0..3 {
                _mm512_storeu_pd(out[d].as_mut_ptr(), u[d]);
                _mm512_storeu_pd(out[d].as_mut_ptr().add(8), u[d + 3]);
            }
            out
        }
    }
}

#[inline(always)]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline(always)]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[inline(always)]
pub(crate) fn reflect_y(a: [f64; 3]) -> [f64; 3] {
    [a[0], -a[1], a[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const CUT: Core = Core::CutOff { radius: 1e-10 };

    /// Closed form for a finite segment: |u| = Γ/(4π h) (cos θ1 − cos θ2) (K&P eq. 2.69).
    #[test]
    fn finite_segment_matches_closed_form() {
        let a = [0.0, -0.7, 0.0];
        let b = [0.0, 1.3, 0.0];
        let p = [0.4, 0.2, -0.3];
        let h = (0.4f64 * 0.4 + 0.3 * 0.3).sqrt();
        let cos1 = (0.2 + 0.7) / ((0.9f64).powi(2) + h * h).sqrt();
        let cos2 = (0.2 - 1.3) / ((1.1f64).powi(2) + h * h).sqrt();
        let mag = (cos1 - cos2) / (4.0 * PI * h);
        let u = segment_velocity(p, a, b, CUT);
        // Direction: e_segment × (perpendicular from line to P) = y × (0.4, 0, −0.3)/h.
        let dir = cross([0.0, 1.0, 0.0], [0.4 / h, 0.0, -0.3 / h]);
        for i in 0..3 {
            assert!(
                (u[i] - mag * dir[i]).abs() < 1e-15,
                "{u:?} vs {:?}",
                scale(dir, mag)
            );
        }
    }

    /// A long segment approaches the semi-infinite / infinite line: Γ/(2π h) for an infinite line,
    /// Γ/(4π h) at the end of a semi-infinite one.
    #[test]
    fn long_segment_approaches_infinite_and_semi_infinite_lines() {
        let big = 1e7;
        let h = 0.25;
        let u = segment_velocity([0.0, 0.0, h], [-big, 0.0, 0.0], [big, 0.0, 0.0], CUT);
        let exact = 1.0 / (2.0 * PI * h);
        assert!((norm(u) - exact).abs() < 1e-12 * exact);
        let u = segment_velocity([0.0, 0.0, h], [0.0, 0.0, 0.0], [big, 0.0, 0.0], CUT);
        let exact = 1.0 / (4.0 * PI * h);
        assert!((norm(u) - exact).abs() < 1e-12 * exact);
        // x × z = −y
        assert!(u[1] < 0.0 && u[0].abs() < 1e-18 && u[2].abs() < 1e-18);
    }

    #[test]
    fn cut_off_and_points_on_the_line_give_zero() {
        let a = [0.0, 0.0, 0.0];
        let b = [1.0, 0.0, 0.0];
        for p in [
            [0.5, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
        ] {
            assert_eq!(segment_velocity(p, a, b, CUT), [0.0; 3]);
            assert_eq!(
                segment_velocity(p, a, b, Core::Vatistas { radius: 0.1 }),
                [0.0; 3]
            );
        }
        let c = Core::CutOff { radius: 0.01 };
        assert_eq!(segment_velocity([0.5, 0.005, 0.0], a, b, c), [0.0; 3]);
        assert!(norm(segment_velocity([0.5, 0.02, 0.0], a, b, c)) > 0.0);
    }

    /// Vatistas n = 2: u = u_BS · h² / sqrt(h⁴ + r_c⁴); bounded near the line, equal far from it.
    #[test]
    fn vatistas_core_scales_the_plain_law() {
        let a = [0.0, 0.0, 0.0];
        let b = [1.0, 0.0, 0.0];
        let rc = 0.05;
        for h in [1e-4, 0.01, 0.05, 0.3, 2.0] {
            let p = [0.3, h, 0.0];
            let plain = segment_velocity(p, a, b, CUT);
            let v = segment_velocity(p, a, b, Core::Vatistas { radius: rc });
            let ratio = h * h / (h.powi(4) + rc.powi(4)).sqrt();
            assert!((norm(v) - ratio * norm(plain)).abs() < 1e-13 * norm(plain));
        }
        let peak = segment_velocity([0.5, rc, 0.0], a, b, Core::Vatistas { radius: rc });
        assert!(norm(peak) < 1.0 / (2.0 * PI * rc));
    }

    /// Smoothed (van Garrel) core: u = u_BS · h² / (h² + r_c²).
    #[test]
    fn smoothed_core_scales_the_plain_law() {
        let a = [0.0, 0.0, 0.0];
        let b = [1.0, 0.0, 0.0];
        let rc = 0.05;
        for h in [1e-4, 0.01, 0.05, 0.3, 2.0] {
            let p = [0.3, 0.0, h];
            let plain = segment_velocity(p, a, b, CUT);
            let v = segment_velocity(p, a, b, Core::Smoothed { radius: rc });
            let ratio = h * h / (h * h + rc * rc);
            assert!((norm(v) - ratio * norm(plain)).abs() < 1e-13 * norm(plain));
        }
    }

    fn random_case(nt: usize, ns: usize) -> (Vec<[f64; 3]>, SegmentSet) {
        // Small LCG: deterministic and dependency-free.
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        };
        let targets: Vec<[f64; 3]> = (0..nt).map(|_| [rnd(), rnd(), rnd()]).collect();
        let mut segs = SegmentSet::new();
        for k in 0..ns {
            let a = [rnd(), rnd(), rnd()];
            let b = [a[0] + 0.3 * rnd(), a[1] + 0.3 * rnd(), a[2] + 0.3 * rnd()];
            let core = match k % 3 {
                0 => CUT,
                1 => Core::Vatistas { radius: 0.02 },
                _ => Core::Smoothed { radius: 0.02 },
            };
            segs.push(a, b, rnd(), core);
        }
        // A target exactly on a segment end and one on a segment's line.
        let s0 = segs.raw()[0];
        let mut targets = targets;
        targets.push([s0[0], s0[1], s0[2]]);
        targets.push([
            s0[0] + 0.5 * s0[6],
            s0[1] + 0.5 * s0[7],
            s0[2] + 0.5 * s0[8],
        ]);
        (targets, segs)
    }

    /// Every build this CPU has against the portable reference, on random segments with both the
    /// cut-off and the Vatistas core (and targets on a segment's end and line). Tolerance: 1e-13 of
    /// the largest velocity (the builds differ by the order of the sums, FMA contraction, the
    /// AVX-512 refined `rsqrt14`, and the single division of the lane-generic build). Prints each
    /// build's largest difference (the margin to the tolerance, e.g. for NEON under emulation).
    #[test]
    fn every_available_path_equals_portable_to_round_off() {
        let mut worst = vec![0.0f64; KernelPath::ALL.len()];
        for (nt, ns) in [(203, 517), (5, 3), (64, 1500)] {
            let (targets, segs) = random_case(nt, ns);
            let mut a = vec![[0.0; 3]; targets.len()];
            induced_velocities_with(KernelPath::Portable, &targets, &segs, &mut a);
            let scale_ref = a.iter().map(|v| norm(*v)).fold(0.0, f64::max);
            for (k, path) in KernelPath::available().into_iter().enumerate() {
                let mut b = vec![[f64::NAN; 3]; targets.len()];
                induced_velocities_with(path, &targets, &segs, &mut b);
                for (x, y) in a.iter().zip(&b) {
                    assert!(x.iter().chain(y.iter()).all(|v| v.is_finite()), "{path}");
                    for i in 0..3 {
                        let scale = scale_ref.max(norm(*x));
                        worst[k] = worst[k].max((x[i] - y[i]).abs() / scale);
                        assert!((x[i] - y[i]).abs() <= 1e-13 * scale, "{path}: {x:?} {y:?}");
                    }
                }
            }
        }
        for (path, w) in KernelPath::available().into_iter().zip(&worst) {
            eprintln!("{path}: largest difference from portable {w:e} of the largest velocity");
        }
    }

    /// Polylines (wake-like chains of segments, every one starting where the one before ends)
    /// with all three cores, targets on the chain points and next to them: the shared end
    /// distances give the velocities of the unchained sum and of the portable build to 1e-13 of
    /// the largest velocity, for every build, across tile boundaries (chains longer than a tile).
    #[test]
    fn chained_segments_equal_the_unchained_sum() {
        let mut state = 0x9E3779B97F4A7C15u64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut segs = SegmentSet::new();
        let mut joints = Vec::new();
        for (line, len) in [1500usize, 7, 1, 300].into_iter().enumerate() {
            let core = match line % 3 {
                0 => CUT,
                1 => Core::Vatistas { radius: 0.02 },
                _ => Core::Smoothed { radius: 0.02 },
            };
            let mut a = [rnd(), rnd(), rnd()];
            for _ in 0..len {
                let b = [
                    a[0] + 0.01 + 0.05 * rnd().abs(),
                    a[1] + 0.02 * rnd(),
                    a[2] + 0.02 * rnd(),
                ];
                segs.push(a, b, rnd(), core);
                joints.push(b);
                a = b;
            }
        }
        assert_eq!(segs.chained(), segs.len() - 4);
        let mut targets: Vec<[f64; 3]> = (0..61).map(|_| [rnd(), rnd(), rnd()]).collect();
        targets.extend(joints.iter().step_by(97).copied());
        targets.extend(joints.iter().step_by(89).map(|p| [p[0], p[1] + 1e-3, p[2]]));
        let plain = segs.unchained();
        assert_eq!(plain.chained(), 0);
        let mut reference = vec![[0.0; 3]; targets.len()];
        induced_velocities_with(KernelPath::Portable, &targets, &plain, &mut reference);
        let scale_ref = reference.iter().map(|v| norm(*v)).fold(0.0, f64::max);
        for path in KernelPath::available() {
            for set in [&segs, &plain] {
                let mut b = vec![[f64::NAN; 3]; targets.len()];
                induced_velocities_with(path, &targets, set, &mut b);
                for (x, y) in reference.iter().zip(&b) {
                    for i in 0..3 {
                        assert!(
                            (x[i] - y[i]).abs() <= 1e-13 * scale_ref,
                            "{path}: {x:?} {y:?}"
                        );
                    }
                }
            }
        }
    }

    /// Straight runs ([`StraightRun`]: lines of chained segments of one core, as a prescribed
    /// wake's columns) give the velocities of the segment-by-segment portable sum to round-off, at
    /// targets far, near, on the line's extension, within the cut-off and on a point, for the
    /// cut-off, smoothed and Vatistas cores; a bent chain and a short chain stay segments.
    #[test]
    fn straight_runs_equal_the_segment_sum() {
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut segs = SegmentSet::new();
        let mut targets: Vec<[f64; 3]> = (0..40).map(|_| [rnd(), rnd(), rnd()]).collect();
        // (segments, kink at the middle point, core)
        let lines = [
            (400usize, 0.0, CUT),
            (30, 0.0, CUT),
            (3, 0.0, CUT),
            (50, 1e-9, CUT),
            (20, 0.0, Core::Vatistas { radius: 0.02 }),
            (7, 0.0, Core::CutOff { radius: 1e-3 }),
            (60, 0.0, Core::Smoothed { radius: 0.01 }),
        ];
        for (n, kink, core) in lines {
            let a0 = [rnd(), rnd(), rnd()];
            let dir = [rnd(), rnd(), rnd()];
            let t = scale(dir, 1.0 / norm(dir));
            let normal = scale(cross(t, [0.3, 0.5, 0.7]), 1.0);
            let mut along = 0.0;
            let mut a = a0;
            for k in 0..n {
                along += 0.005 + 0.02 * rnd().abs();
                let off = if k >= n / 2 { kink * along } else { 0.0 };
                let b = add(add(a0, scale(t, along)), scale(normal, off));
                segs.push(a, b, rnd(), core);
                if k % 37 == 5 && kink == 0.0 {
                    // near the line, on its extension, on a point, within the cut-off (not on
                    // the bent chain: a point on one piece's extension passes the other piece's
                    // line at 1e-10, where both formulas lose every digit to cancellation)
                    targets.push(add(a, scale(normal, 1e-3)));
                    targets.push(add(a0, scale(t, -0.3)));
                    targets.push(a);
                    targets.push(add(a, scale(normal, 1e-12)));
                }
                a = b;
            }
        }
        let (runs, rest) = segs.straight_runs();
        let mut lengths: Vec<usize> = runs.iter().map(|r| r.s.len() - 1).collect();
        lengths.sort_unstable();
        // The 400-, 30- and 7-segment straight cut-off chains, the 20-segment Vatistas one and
        // the 60-segment smoothed one whole; the bent one (50 segments, a 1e-9 kink in the
        // middle) only in pieces on either side of its kink; the 3-segment chain not at all.
        assert_eq!(lengths.len(), 7, "{lengths:?}");
        let whole: Vec<usize> = lengths.iter().copied().filter(|&l| l > 26).collect();
        assert_eq!(whole, [30, 60, 400], "{lengths:?}");
        assert_eq!(
            lengths.iter().filter(|&&l| l == 7 || l == 20).count(),
            2,
            "{lengths:?}"
        );
        assert!(
            lengths
                .iter()
                .filter(|&&l| l != 7 && l != 20 && l <= 26)
                .count()
                == 2,
            "{lengths:?}"
        );
        assert_eq!(
            runs.iter().map(|r| r.s.len() - 1).sum::<usize>() + rest.len(),
            segs.len()
        );
        let mut reference = vec![[0.0; 3]; targets.len()];
        induced_velocities_with(KernelPath::Portable, &targets, &segs, &mut reference);
        let scale_ref = reference.iter().map(|v| norm(*v)).fold(0.0, f64::max);
        // Far targets to 1e-13 of the largest velocity. At the targets 1e-3 from a line both
        // formulas lose digits on the line's distant segments (their c_{k+1} − c_k, or K&P's
        // r0·(r1/|r1| − r2/|r2|), is a difference of numbers near ±1): 7.4e-13 measured, 1e-12
        // allowed (the Python parity tolerance).
        let (mut far, mut near): (f64, f64) = (0.0, 0.0);
        for path in KernelPath::available() {
            let mut b = vec![[f64::NAN; 3]; targets.len()];
            induced_velocities_with(path, &targets, &segs, &mut b);
            for (j, (x, y)) in reference.iter().zip(&b).enumerate() {
                for i in 0..3 {
                    assert!(y[i].is_finite(), "{path}: {y:?}");
                    let e = (x[i] - y[i]).abs() / scale_ref;
                    if j < 40 {
                        far = far.max(e);
                    } else {
                        near = near.max(e);
                    }
                }
            }
        }
        assert!(far <= 1e-13, "far targets: {far:e} of the largest velocity");
        assert!(near <= 1e-12, "targets on and near the lines: {near:e}");
        let worst = far.max(near);
        eprintln!("straight runs: largest difference {worst:e} of the largest velocity");
    }

    /// A tile of cut-off segments only (the lane-generic build's variant without the third root).
    #[test]
    fn cut_off_only_tiles_equal_portable() {
        let (targets, mixed) = random_case(41, 300);
        let mut segs = SegmentSet::new();
        for s in mixed.raw() {
            let a = [s[0], s[1], s[2]];
            segs.push(a, add(a, [s[3], s[4], s[5]]), s[6] / INV_FOUR_PI, CUT);
        }
        let mut a = vec![[0.0; 3]; targets.len()];
        induced_velocities_with(KernelPath::Portable, &targets, &segs, &mut a);
        let scale_ref = a.iter().map(|v| norm(*v)).fold(0.0, f64::max);
        for path in KernelPath::available() {
            let mut b = vec![[0.0; 3]; targets.len()];
            induced_velocities_with(path, &targets, &segs, &mut b);
            for (x, y) in a.iter().zip(&b) {
                for i in 0..3 {
                    assert!(
                        (x[i] - y[i]).abs() <= 1e-13 * scale_ref,
                        "{path}: {x:?} {y:?}"
                    );
                }
            }
        }
    }

    /// The normal wash of every build against the scalar law pair by pair. Tolerance: 1e-14 of the
    /// pair's velocity for the portable build, 1e-11 for the others (a refined `rsqrt` or the
    /// rearranged single division differs from `sqrt` and `/` by ~1e-16, and the difference of
    /// the two end terms loses up to a few digits more near a segment end).
    #[test]
    fn normal_wash_of_every_path_equals_the_scalar_law() {
        let (targets, segs) = random_case(37, 61);
        let normals: Vec<[f64; 3]> = targets
            .iter()
            .map(|p| {
                let n = norm(*p).max(1e-3);
                [p[1] / n, -p[0] / n, p[2] / n]
            })
            .collect();
        let ns = segs.len();
        for path in KernelPath::available() {
            let mut b = vec![f64::NAN; targets.len() * ns];
            normal_wash(path, &targets, &normals, &segs, &mut b);
            let tol = if path == KernelPath::Portable {
                1e-14
            } else {
                1e-11
            };
            let mut worst = 0.0f64;
            for (i, (p, nv)) in targets.iter().zip(&normals).enumerate() {
                for (j, s) in segs.raw().iter().enumerate() {
                    let v = kernel_packed(*p, s);
                    let exact = dot(v, *nv);
                    let scale = norm(v).max(1e-300);
                    worst = worst.max((b[i * ns + j] - exact).abs() / scale);
                    assert!(
                        (b[i * ns + j] - exact).abs() <= tol * scale,
                        "{path}: {} {exact}",
                        b[i * ns + j]
                    );
                }
            }
            eprintln!("{path} normal wash: largest difference {worst:e} of the pair's velocity");
        }
        // A zero-length segment kept by push_indexed induces exactly zero.
        let mut z = SegmentSet::new();
        z.push_indexed([0.1, 0.2, 0.3], [0.1, 0.2, 0.3], 1.0, CUT);
        for path in KernelPath::available() {
            let mut o = [1.0];
            normal_wash(path, &[[0.5, 0.5, 0.5]], &[[0.0, 0.0, 1.0]], &z, &mut o);
            assert_eq!(o[0], 0.0, "{path}");
        }
    }

    #[test]
    fn batched_sum_equals_scalar_sum() {
        let (targets, segs) = random_case(17, 40);
        let mut out = vec![[0.0; 3]; targets.len()];
        induced_velocities(&targets, &segs, &mut out);
        for (p, o) in targets.iter().zip(&out) {
            let mut u = [0.0; 3];
            for s in segs.raw() {
                let v = kernel_packed(*p, s);
                u = add(u, v);
            }
            for i in 0..3 {
                assert!((u[i] - o[i]).abs() <= 1e-13 * norm(u).max(1e-300));
            }
        }
    }

    /// The image across y = 0 doubles the velocity of a symmetric configuration's y = 0 plane
    /// normal component and cancels the y component on the plane (no flow through the wall).
    #[test]
    fn mirror_image_gives_no_flow_through_the_plane() {
        let mut segs = SegmentSet::new();
        segs.push_mirrored([0.1, 0.2, 0.0], [0.5, 0.9, 0.1], 1.3, CUT, true);
        let mut out = [[0.0; 3]];
        induced_velocities(&[[0.7, 0.0, 0.3]], &segs, &mut out);
        assert!(out[0][1].abs() < 1e-15);
        assert!(norm(out[0]) > 1e-3);
    }
}
