//! The unsteady vortex-ring solver (Katz & Plotkin §13.12, "unsteady motion of a thin wing"),
//! in the wing's frame with the free stream V∞ = V (cos α, 0, sin α) blowing past it.
//!
//! Per time step ([`UnsteadyVlm::step`]); geometry and surface velocity at the new time are set
//! beforehand with [`UnsteadyVlm::update_geometry`]:
//! 1. the wake's point row 0 follows the trailing ring row (done by `update_geometry`);
//! 2. boundary condition at every collocation point k (K&P eq. 13.139):
//!    `Σ_l A_kl Γ_l = −(V∞ − V_body,k + V_wake,k) · n_k`, V_body the point's own velocity (given
//!    from outside), V_wake the velocity induced by the shed rings (cut-off core);
//! 3. `A` is factorised once per geometry ([`crate::influence::InfluenceSolver`]). On a deforming
//!    surface (any corner moved) the new `A` is assembled every step, and by default
//!    ([`FlowConfig::reuse_factorisation`]) solved by iterative refinement on the factorisation of an
//!    earlier geometry, `Γ ← Γ + LU⁻¹ (b − A Γ)` until the residual is at round-off
//!    (`‖b − AΓ‖ ≤ 1e-14 ‖b‖`): the same Γ as a fresh LU to round-off, at the cost of a few
//!    matrix–vector products. `A` is refactorised when refinement contracts slower than
//!    [`REFACTOR_CONTRACTION`] per sweep (the surface has moved too far from the factorised one);
//! 4. loads ([`crate::loads`]): Kutta–Joukowski on every bound segment with the local velocity,
//!    plus ρ ∂Γ/∂t ΔS n; C_L, C_D (induced), C_My;
//! 5. shed (Kutta condition: the new wake row carries the trailing-edge Γ) and convect the wake
//!    ([`crate::wake`]); time += Δt.
//!
//! The n-th call of `step` solves at t = nΔt (the motion starts at t = 0): its geometry is the one
//! given just before it. [`UnsteadyVlm::solve_steady`] solves the steady problem on the current
//! geometry with the wake frozen along the free stream (K&P §12.3) and seeds the time-stepping wake
//! with that steady wake, so an unsteady run can start from it.

use crate::biot_savart::{
    add, cross, default_path, dot, induced_velocities, norm, reflect_y, scale, sub, Core,
    SegmentSet,
};
use crate::error::{Result, VlmError};
use crate::influence::{
    bound_edges, dot_slices, influence_matrix, influence_matrix_rows, BoundEdge, InfluenceSolver,
};
use crate::lattice::{Lattice, NONE};
use crate::loads::{dgamma_dt, edge_panels, kutta_joukowski, trefftz_plane};
use crate::ring_grid::RingGrid;
use crate::wake::Wake;

/// Largest bound-velocity matrix (bytes) a rigid geometry keeps for its loads: one that stays in a
/// typical L3 cache, where `B Γ` (3 multiply-adds and 24 bytes per midpoint and ring) beats the
/// pairwise sum (two pairs per midpoint and ring, ~4 ns per core on AVX2); 13 × 30 rings: 7.7 MB.
const BOUND_VELOCITY_MATRIX_BYTES: usize = 24 << 20;

/// Relative residual `‖b − AΓ‖ / ‖b‖` at which refinement on a stale factorisation stops.
pub const REFINEMENT_TOLERANCE: f64 = 1e-14;
/// Most refinement sweeps per solve before `A` is refactorised.
const MAX_REFINEMENT_SWEEPS: usize = 10;
/// A stale factorisation is replaced after a solve whose first sweep reduced the residual by less
/// than this factor (the next steps would need many sweeps). A sweep (one product with A, one LU
/// solve) costs ~2·n² flops against ~(2/3)·n³ for a new LU: 130 sweeps for the paper's 390 panels.
pub const REFACTOR_CONTRACTION: f64 = 0.05;

/// Settings of a flow solution. Lengths in metres, speeds m/s, density kg/m³.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowConfig {
    /// Free-stream speed V (> 0).
    pub speed: f64,
    /// Air density ρ (> 0).
    pub density: f64,
    /// Angle of the free stream to the x axis in the x–z plane, degrees (positive from below).
    pub alpha_deg: f64,
    /// Time step Δt (> 0). The paper uses Δx / V (panel length over speed).
    pub dt: f64,
    /// Most wake ring rows kept (≥ 1); older rows are dropped.
    pub wake_rows: usize,
    /// Point rows of the wake convected with the local (induced) velocity; the rest with V∞.
    pub free_wake_rows: usize,
    /// Add the image of lattice and wake across y = 0.
    pub mirror_y0: bool,
    /// Cut-off radius of the surface kernels, as a fraction of the mean chordwise panel length.
    pub cutoff_ratio: f64,
    /// Vatistas core radius for velocities at wake points, as a fraction of the mean panel length.
    pub core_ratio: f64,
    /// A smoothed (van Garrel) core of this radius (m) for every velocity on the surface in place of
    /// the cut-off (None: Katz & Plotkin's cut-off). PteraSoftware uses 0.03 × its mean chord.
    pub surface_core: Option<f64>,
    /// Order (1 or 2) of the backward difference for ∂Γ/∂t.
    pub dgamma_dt_order: usize,
    /// Fast loads: take the wake-induced velocity at a bound segment from the collocation points of
    /// its panels (as K&P §13.12 do for the whole panel) instead of evaluating the wake at every
    /// segment midpoint; a third of the wake work per step. Exact bound-induced velocities are kept.
    pub wake_velocity_at_collocation: bool,
    /// On a deforming surface, solve each step's new influence matrix by iterative refinement on
    /// an earlier factorisation instead of a new LU (module documentation, item 3). Γ agrees with
    /// a fresh LU to round-off; only the cost changes.
    pub reuse_factorisation: bool,
    /// Give the trailing ring segment the Kutta–Joukowski force of its net circulation, which includes
    /// the vorticity shed over the last step (Γ_w0 − Γ_TE) — the default, as corofsi always did. That
    /// vorticity is force-free in the limit Δt → 0, and the force is the time march's first-order Δt
    /// error (docs/flutter.md, "The time march's default dt"); `false` leaves the trailing segment
    /// without force, as Katz & Plotkin's panel loads (§13.12, leading segment of each ring) do.
    pub shed_vorticity_force: bool,
    /// Far wake: the wake rows more than this many reference chords behind the trailing edge (by
    /// row count × V∞Δt) enter the surface velocities as coarse rings of
    /// [`crate::wake::FAR_WAKE_GROUP`] rows ([`crate::wake::Wake::push_segments_far`]); None (the
    /// default): every row exactly.
    pub far_wake_chords: Option<f64>,
    /// Reference area S (default: the lattice's panel area).
    pub reference_area: Option<f64>,
    /// Reference chord c (default: S divided by the y extent of the lattice).
    pub reference_chord: Option<f64>,
}

impl FlowConfig {
    pub fn new(speed: f64, dt: f64) -> Self {
        Self {
            speed,
            density: 1.225,
            alpha_deg: 0.0,
            dt,
            wake_rows: 400,
            free_wake_rows: 0,
            mirror_y0: false,
            cutoff_ratio: 1e-6,
            core_ratio: 0.1,
            surface_core: None,
            dgamma_dt_order: 2,
            wake_velocity_at_collocation: false,
            reuse_factorisation: true,
            shed_vorticity_force: true,
            far_wake_chords: None,
            reference_area: None,
            reference_chord: None,
        }
    }

    fn validate(&self) -> Result<()> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(VlmError::Value {
                    name,
                    value: v,
                    reason: "must be a positive finite number".into(),
                })
            }
        };
        pos("speed", self.speed)?;
        pos("density", self.density)?;
        pos("dt", self.dt)?;
        pos("cutoff_ratio", self.cutoff_ratio)?;
        pos("core_ratio", self.core_ratio)?;
        if !self.alpha_deg.is_finite() || self.alpha_deg.abs() >= 90.0 {
            return Err(VlmError::Value {
                name: "alpha_deg",
                value: self.alpha_deg,
                reason: "must lie in (-90, 90)".into(),
            });
        }
        if self.wake_rows == 0 {
            return Err(VlmError::Value {
                name: "wake_rows",
                value: 0.0,
                reason: "must be at least 1".into(),
            });
        }
        if !matches!(self.dgamma_dt_order, 1 | 2) {
            return Err(VlmError::Value {
                name: "dgamma_dt_order",
                value: self.dgamma_dt_order as f64,
                reason: "must be 1 or 2".into(),
            });
        }
        if let Some(r) = self.surface_core {
            pos("surface_core", r)?;
        }
        if let Some(c) = self.far_wake_chords {
            pos("far_wake_chords", c)?;
        }
        if let Some(s) = self.reference_area {
            pos("reference_area", s)?;
        }
        if let Some(c) = self.reference_chord {
            pos("reference_chord", c)?;
        }
        Ok(())
    }
}

/// Wall time [`UnsteadyVlm::step`] spent per phase, seconds summed over all steps since the
/// solver was made (for the profile in benches/README.md; a few `Instant::now` calls per step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepProfile {
    /// Steps timed.
    pub steps: usize,
    /// Influence matrix assembly and factorisation (a new or moved geometry).
    pub influence: f64,
    /// The wake's segment list and the target list (collocation points, segment midpoints).
    pub wake_segments: f64,
    /// The wake-induced velocity at those targets (the Biot–Savart kernel).
    pub wake_velocity: f64,
    /// Right-hand side and the solve for Γ (with refinement on a stale factorisation).
    pub solve: f64,
    /// Loads: bound-induced velocity at the segment midpoints (kernel), Kutta–Joukowski,
    /// ∂Γ/∂t, coefficients, Trefftz plane.
    pub loads: f64,
    /// Shedding and convection of the wake (with the free-wake velocities when asked).
    pub convect: f64,
}

impl StepProfile {
    /// Sum of the phases, seconds.
    pub fn total(&self) -> f64 {
        self.influence
            + self.wake_segments
            + self.wake_velocity
            + self.solve
            + self.loads
            + self.convect
    }
}

/// Force and moment coefficients of one solution.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Coefficients {
    pub cl: f64,
    /// Induced drag: Trefftz plane after `solve_steady`, panel forces after `step`.
    pub cdi: f64,
    pub cmy: f64,
    /// Induced drag from the panel forces (both modes).
    pub cd_forces: f64,
    /// Induced drag from the Trefftz plane with the current trailing-edge circulation.
    pub cdi_trefftz: f64,
}

/// The unsteady vortex-ring lattice (see the module documentation).
#[derive(Debug)]
pub struct UnsteadyVlm {
    cfg: FlowConfig,
    lattice: Lattice,
    edges: Vec<BoundEdge>,
    solver: Option<InfluenceSolver>,
    /// The factorisation in `solver` belongs to an earlier geometry (refinement on `matrix`).
    solver_stale: bool,
    /// Row-major influence matrix of the current geometry while `solver_stale`.
    matrix: Vec<f64>,
    steady_solver: Option<InfluenceSolver>,
    refinement_sweeps: usize,
    body_velocity: Vec<[f64; 3]>,
    gamma: Vec<f64>,
    gamma_prev: Vec<f64>,
    gamma_prev2: Vec<f64>,
    history: usize,
    wake: Wake,
    time: f64,
    steps: usize,
    factorisations: usize,
    panel_forces: Vec<[f64; 3]>,
    load_points: Vec<[f64; 3]>,
    coefficients: Coefficients,
    max_wake_velocity: f64,
    freestream: [f64; 3],
    drag_dir: [f64; 3],
    lift_dir: [f64; 3],
    profile: StepProfile,
    /// Unsteady steps solved on the current geometry (0 after a change of corners).
    steps_on_geometry: usize,
    /// On a geometry held for more than one step: the bound rings' velocity at the segment
    /// midpoints per unit Γ ([`BoundVelocity`]), so the loads take `Bᵀ Γ` instead of the pairwise
    /// sum.
    bound_velocity: Option<BoundVelocity>,
}

/// The bound rings' velocity at the bound segments' midpoints per unit Γ, transposed (rings ×
/// components, [`bound_velocity_matrix`]), kept while the geometry is held: the loads take `Bᵀ Γ`.
#[derive(Debug, Clone)]
enum BoundVelocity {
    /// All three components (columns `3k + d`).
    Full(faer::Mat<f64>),
    /// A lattice in a plane z = const (a flat wing in its own frame): every segment and midpoint
    /// lies in the plane, so the in-plane components of `B` are exactly zero (checked) and only the
    /// normal one is kept (columns `k`): a third of the bytes that `Bᵀ Γ` reads every step.
    Normal(faer::Mat<f64>),
}

impl BoundVelocity {
    fn new(full: faer::Mat<f64>) -> Self {
        let mids = full.ncols() / 3;
        let in_plane_zero =
            (0..mids).all(|k| (0..2).all(|d| full.col(3 * k + d).iter().all(|&v| v == 0.0)));
        if in_plane_zero {
            BoundVelocity::Normal(faer::Mat::from_fn(full.nrows(), mids, |r, k| {
                full[(r, 3 * k + 2)]
            }))
        } else {
            BoundVelocity::Full(full)
        }
    }

    /// `Bᵀ Γ`: the velocity at every midpoint.
    fn apply(&self, gamma: &[f64], out: &mut [[f64; 3]]) {
        let b = match self {
            BoundVelocity::Full(b) | BoundVelocity::Normal(b) => b,
        };
        let mut v = faer::Mat::<f64>::zeros(b.ncols(), 1);
        faer::linalg::matmul::matmul(
            &mut v,
            faer::Accum::Replace,
            b.transpose(),
            faer::ColRef::from_slice(gamma).as_mat(),
            1.0,
            faer::Par::rayon(0),
        );
        for (k, u) in out.iter_mut().enumerate() {
            *u = match self {
                BoundVelocity::Full(_) => [v[(3 * k, 0)], v[(3 * k + 1, 0)], v[(3 * k + 2, 0)]],
                BoundVelocity::Normal(_) => [0.0, 0.0, v[(k, 0)]],
            };
        }
    }
}

impl UnsteadyVlm {
    /// A solver on the (m+1)×(n+1) corner grid (row-major), at rest (no wake, Γ = 0).
    pub fn new(m: usize, n: usize, corners: &[[f64; 3]], cfg: FlowConfig) -> Result<Self> {
        // Refuse an impossible COROFSI_KERNELS here, once, rather than in a kernel.
        kernel_dispatch::active()?;
        cfg.validate()?;
        let lattice = Lattice::new(m, n, corners)?;
        let a = cfg.alpha_deg.to_radians();
        let drag_dir = [a.cos(), 0.0, a.sin()];
        let lift_dir = [-a.sin(), 0.0, a.cos()];
        let wake = Wake::new(lattice.trailing_ring_points())?;
        let np = m * n;
        let load_points = lattice.quarter_chord_points();
        Ok(Self {
            freestream: scale(drag_dir, cfg.speed),
            drag_dir,
            lift_dir,
            edges: bound_edges(&lattice, None),
            lattice,
            cfg,
            solver: None,
            solver_stale: false,
            matrix: Vec::new(),
            steady_solver: None,
            refinement_sweeps: 0,
            body_velocity: vec![[0.0; 3]; np],
            gamma: vec![0.0; np],
            gamma_prev: vec![0.0; np],
            gamma_prev2: vec![0.0; np],
            history: 0,
            wake,
            time: 0.0,
            steps: 0,
            factorisations: 0,
            panel_forces: vec![[0.0; 3]; np],
            load_points,
            coefficients: Coefficients::default(),
            max_wake_velocity: 0.0,
            profile: StepProfile::default(),
            steps_on_geometry: 0,
            bound_velocity: None,
        })
    }

    pub fn config(&self) -> &FlowConfig {
        &self.cfg
    }
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }
    pub fn wake(&self) -> &Wake {
        &self.wake
    }
    /// Ring circulations Γ (M·N, row-major), m²/s.
    pub fn gamma(&self) -> &[f64] {
        &self.gamma
    }
    pub fn panel_forces(&self) -> &[[f64; 3]] {
        &self.panel_forces
    }
    /// Points where [`Self::panel_forces`] act: each panel's quarter-chord point at mid span.
    pub fn load_points(&self) -> &[[f64; 3]] {
        &self.load_points
    }
    pub fn coefficients(&self) -> Coefficients {
        self.coefficients
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn steps(&self) -> usize {
        self.steps
    }
    /// How many times an influence matrix was factorised (reuse diagnostics).
    pub fn factorisations(&self) -> usize {
        self.factorisations
    }
    /// Iterative-refinement sweeps spent on stale factorisations (reuse diagnostics).
    pub fn refinement_sweeps(&self) -> usize {
        self.refinement_sweeps
    }
    /// Wall time per phase of the steps so far ([`StepProfile`]).
    pub fn step_profile(&self) -> StepProfile {
        self.profile
    }
    /// Largest wake-induced speed at a collocation point in the last step (m/s).
    pub fn max_wake_velocity(&self) -> f64 {
        self.max_wake_velocity
    }
    pub fn freestream(&self) -> [f64; 3] {
        self.freestream
    }
    pub fn reference_area(&self) -> f64 {
        self.cfg
            .reference_area
            .unwrap_or_else(|| self.lattice.area())
    }
    pub fn reference_chord(&self) -> f64 {
        self.cfg.reference_chord.unwrap_or_else(|| {
            let b = self.lattice.span_y();
            if b > 0.0 {
                self.reference_area() / b
            } else {
                self.lattice.mean_panel_chord() * self.lattice.m() as f64
            }
        })
    }
    /// The kernel for velocities on the surface (collocation points, bound segment midpoints).
    fn surface_core(&self) -> Core {
        match self.cfg.surface_core {
            Some(radius) => Core::Smoothed { radius },
            None => Core::CutOff {
                radius: self.cfg.cutoff_ratio * self.lattice.mean_panel_chord(),
            },
        }
    }
    fn core_radius(&self) -> f64 {
        self.cfg.core_ratio * self.lattice.mean_panel_chord()
    }

    /// Set the surface at the next solution time: corner grid (same shape) and the velocity of each
    /// collocation point (None: at rest). The influence matrix is kept if no corner moved.
    pub fn update_geometry(
        &mut self,
        corners: &[[f64; 3]],
        collocation_velocity: Option<&[[f64; 3]]>,
    ) -> Result<()> {
        let np = self.lattice.n_panels();
        if let Some(v) = collocation_velocity {
            if v.len() != np {
                return Err(VlmError::Shape {
                    what: "collocation velocity",
                    expected: np,
                    got: v.len(),
                });
            }
            if v.iter().flatten().any(|x| !x.is_finite()) {
                return Err(VlmError::NonFinite("collocation velocity"));
            }
        }
        if corners != self.lattice.corners() {
            let lattice = Lattice::new(self.lattice.m(), self.lattice.n(), corners)?;
            self.wake.attach(lattice.trailing_ring_points())?;
            self.edges = bound_edges(&lattice, None);
            self.load_points = lattice.quarter_chord_points();
            self.lattice = lattice;
            if self.cfg.reuse_factorisation && self.solver.is_some() {
                self.solver_stale = true;
            } else {
                self.solver = None;
            }
            self.matrix.clear();
            self.steady_solver = None;
            self.steps_on_geometry = 0;
            self.bound_velocity = None;
        }
        match collocation_velocity {
            Some(v) => self.body_velocity.copy_from_slice(v),
            None => self.body_velocity.iter_mut().for_each(|v| *v = [0.0; 3]),
        }
        Ok(())
    }

    /// Induced velocity (lattice with the current Γ, and wake) at arbitrary points, cut-off core.
    pub fn induced_velocity_at(&self, targets: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let core = self.surface_core();
        let mut set = SegmentSet::with_capacity(self.edges.len() + 2 * self.wake.gamma().len());
        push_bound_chains(
            &mut set,
            &self.edges,
            |k| self.edges[k].strength(&self.gamma),
            core,
            self.cfg.mirror_y0,
            (self.lattice.m(), self.lattice.n()),
        );
        self.wake.push_segments(core, self.cfg.mirror_y0, &mut set);
        let mut out = vec![[0.0; 3]; targets.len()];
        induced_velocities(targets, &set, &mut out);
        out
    }

    fn rhs(&self, wake_velocity: &[[f64; 3]]) -> Vec<f64> {
        let nv = self.lattice.normals();
        (0..self.lattice.n_panels())
            .map(|k| {
                let v = add(
                    sub(self.freestream, self.body_velocity[k]),
                    wake_velocity[k],
                );
                -dot(v, nv[k])
            })
            .collect()
    }

    /// Steady solution on the current geometry, the wake frozen along the free stream.
    pub fn solve_steady(&mut self) -> Result<()> {
        let (m, n) = (self.lattice.m(), self.lattice.n());
        let far = 1e3 * (self.lattice.span_y() + self.lattice.mean_panel_chord() * m as f64);
        let wake_vec = scale(self.drag_dir, far);
        let edges = bound_edges(&self.lattice, Some(wake_vec));
        if self.steady_solver.is_none() {
            let a = influence_matrix(
                &self.lattice,
                &edges,
                self.surface_core(),
                self.cfg.mirror_y0,
            );
            self.steady_solver = Some(InfluenceSolver::new(&a)?);
            self.factorisations += 1;
        }
        let zero = vec![[0.0; 3]; self.lattice.n_panels()];
        let mut g = self.rhs(&zero);
        if let Some(s) = &self.steady_solver {
            s.solve_in_place(&mut g)?;
        }
        // Bound edges are all but the n + 1 legs and n far edges appended last.
        let n_bound = edges.len() - (2 * n + 1);
        let strengths: Vec<f64> = edges.iter().map(|e| e.strength(&g)).collect();
        // Panel assignment: the steady list lacks the trailing spanwise row (indices m·n .. (m+1)·n).
        let index_map: Vec<usize> = (0..n_bound)
            .map(|k| if k < m * n { k } else { k + n })
            .collect();
        self.gamma = g;
        self.compute_loads(
            &edges[..n_bound],
            &strengths[..n_bound],
            &index_map,
            &edges,
            &strengths,
            None,
            &[],
        )?;
        let te_gamma = self.gamma[(m - 1) * n..].to_vec();
        self.set_trefftz(&te_gamma, true);
        self.gamma_prev = self.gamma.clone();
        self.gamma_prev2 = self.gamma.clone();
        self.history = 2;
        self.wake = Wake::frozen(
            self.lattice.trailing_ring_points(),
            &te_gamma,
            scale(self.freestream, self.cfg.dt),
            self.cfg.wake_rows,
        )?;
        Ok(())
    }

    fn set_trefftz(&mut self, te_gamma: &[f64], steady: bool) {
        let (lr, dr) = trefftz_plane(
            self.lattice.trailing_ring_points(),
            te_gamma,
            [0.0, 1.0, 0.0],
            self.lift_dir,
            self.cfg.mirror_y0,
        );
        let _ = lr;
        let q = 0.5 * self.cfg.density * self.cfg.speed * self.cfg.speed;
        let cdi = self.cfg.density * dr / (q * self.reference_area());
        self.coefficients.cdi_trefftz = cdi;
        self.coefficients.cdi = if steady {
            cdi
        } else {
            self.coefficients.cd_forces
        };
    }

    /// One unsteady step (see the module documentation): solve at t + Δt, loads, shed and convect.
    pub fn step(&mut self) -> Result<()> {
        let (m, n) = (self.lattice.m(), self.lattice.n());
        let np = m * n;
        let mut clock = std::time::Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = std::time::Instant::now();
            *slot += (now - clock).as_secs_f64();
            clock = now;
        };
        let mut prof = self.profile;
        if self.solver.is_none() {
            let a = influence_matrix(
                &self.lattice,
                &self.edges,
                self.surface_core(),
                self.cfg.mirror_y0,
            );
            self.solver = Some(InfluenceSolver::new(&a)?);
            self.factorisations += 1;
        } else if self.solver_stale && self.matrix.is_empty() {
            self.matrix = influence_matrix_rows(
                &self.lattice,
                &self.edges,
                self.surface_core(),
                self.cfg.mirror_y0,
            );
        }
        lap(&mut prof.influence);
        let cut = self.surface_core();
        let mirror = self.cfg.mirror_y0;
        // Wake-induced velocity at the collocation points and the bound edge midpoints together.
        let mut wake_set = SegmentSet::with_capacity(2 * self.wake.gamma().len() + n + 1);
        match self.cfg.far_wake_chords {
            Some(chords) => {
                let row = self.cfg.speed * self.cfg.dt;
                let near = (chords * self.reference_chord() / row).ceil() as usize;
                self.wake
                    .push_segments_far(cut, mirror, near, &mut wake_set);
            }
            None => self.wake.push_segments(cut, mirror, &mut wake_set),
        }
        let mids: Vec<[f64; 3]> = self
            .edges
            .iter()
            .map(|e| scale(add(e.a, e.b), 0.5))
            .collect();
        let fast = self.cfg.wake_velocity_at_collocation;
        let mut targets = Vec::with_capacity(np + mids.len());
        targets.extend_from_slice(self.lattice.collocation_points());
        if !fast {
            targets.extend_from_slice(&mids);
        }
        let mut vw = vec![[0.0; 3]; targets.len()];
        lap(&mut prof.wake_segments);
        induced_velocities(&targets, &wake_set, &mut vw);
        lap(&mut prof.wake_velocity);
        if fast {
            for k in 0..mids.len() {
                let mut v = [0.0; 3];
                for (p, w) in edge_panels(k, m, n) {
                    v = add(v, scale(vw[p], w));
                }
                vw.push(v);
            }
        }
        self.max_wake_velocity = vw[..np].iter().map(|v| norm(*v)).fold(0.0, f64::max);
        let mut g = self.rhs(&vw[..np]);
        self.solve_bound(&mut g)?;
        lap(&mut prof.solve);
        // Net edge strengths; the trailing spanwise edges also carry the newest wake ring.
        let newest = self.wake.newest_gamma();
        let mut strengths: Vec<f64> = self.edges.iter().map(|e| e.strength(&g)).collect();
        for j in 0..n {
            strengths[m * n + j] += newest[j];
        }
        let index_map: Vec<usize> = (0..self.edges.len()).collect();
        self.gamma = g;
        let edges = std::mem::take(&mut self.edges);
        // The force strengths: without the shed vorticity's force the trailing segments carry none.
        let mut force = strengths.clone();
        if !self.cfg.shed_vorticity_force {
            force[m * n..(m + 1) * n].iter_mut().for_each(|f| *f = 0.0);
        }
        let res = self.compute_loads(
            &edges,
            &force,
            &index_map,
            &edges,
            &strengths,
            Some(&vw[np..]),
            &newest,
        );
        self.edges = edges;
        res?;
        let te_gamma = self.gamma[(m - 1) * n..].to_vec();
        self.set_trefftz(&te_gamma, false);
        lap(&mut prof.loads);
        // Shed and convect.
        let velocity = self.wake_point_velocities();
        self.wake
            .shed_and_convect(&te_gamma, &velocity, self.cfg.dt, self.cfg.wake_rows)?;
        self.gamma_prev2 = std::mem::replace(&mut self.gamma_prev, self.gamma.clone());
        self.history += 1;
        self.steps += 1;
        self.time += self.cfg.dt;
        lap(&mut prof.convect);
        self.steps_on_geometry += 1;
        prof.steps += 1;
        self.profile = prof;
        Ok(())
    }

    /// Solve `A Γ = b` in place for the current geometry: directly with a current factorisation, by
    /// iterative refinement on a stale one (module documentation, item 3), refactorising `A` when
    /// refinement stalls or contracts slower than [`REFACTOR_CONTRACTION`].
    fn solve_bound(&mut self, g: &mut [f64]) -> Result<()> {
        let Some(solver) = &self.solver else {
            return Ok(());
        };
        if !self.solver_stale {
            return solver.solve_in_place(g);
        }
        let np = g.len();
        let b = g.to_vec();
        let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        solver.solve_in_place(g)?;
        let mut r = vec![0.0; np];
        // Residual norms after 0, 1, 2, ... correction sweeps.
        let mut history: Vec<f64> = Vec::with_capacity(MAX_REFINEMENT_SWEEPS + 1);
        let mut converged = false;
        for _ in 0..=MAX_REFINEMENT_SWEEPS {
            for (k, rk) in r.iter_mut().enumerate() {
                *rk = b[k] - dot_slices(&self.matrix[k * np..(k + 1) * np], g);
            }
            let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !rn.is_finite() {
                break;
            }
            if rn <= REFINEMENT_TOLERANCE * bn {
                converged = true;
                break;
            }
            if history.last().is_some_and(|&last| rn > 0.5 * last) {
                // Stalled above the tolerance: the factorisation is too far off.
                break;
            }
            history.push(rn);
            solver.solve_in_place(&mut r)?;
            for (x, d) in g.iter_mut().zip(&r) {
                *x += d;
            }
            self.refinement_sweeps += 1;
        }
        // Contraction of the first sweep; slow ones mean many sweeps on the next steps.
        let slow = history.len() >= 2 && history[1] > REFACTOR_CONTRACTION * history[0];
        if !converged || slow {
            let a = faer::Mat::from_fn(np, np, |i, j| self.matrix[i * np + j]);
            let fresh = InfluenceSolver::new(&a)?;
            self.factorisations += 1;
            if !converged {
                g.copy_from_slice(&b);
                fresh.solve_in_place(g)?;
            }
            self.solver = Some(fresh);
            self.solver_stale = false;
            self.matrix.clear();
        }
        Ok(())
    }

    /// Velocity of every wake point: V∞, plus for the first `free_wake_rows` point rows the velocity
    /// induced by lattice and wake with Vatistas cores.
    fn wake_point_velocities(&self) -> Vec<[f64; 3]> {
        let pts = self.wake.points();
        let mut vel = vec![self.freestream; pts.len()];
        let w = self.lattice.n() + 1;
        let free = (self.cfg.free_wake_rows * w).min(pts.len());
        if free == 0 {
            return vel;
        }
        let core = Core::Vatistas {
            radius: self.core_radius(),
        };
        let mirror = self.cfg.mirror_y0;
        let mut set = SegmentSet::with_capacity(self.edges.len() + 2 * self.wake.gamma().len());
        push_bound_chains(
            &mut set,
            &self.edges,
            |k| self.edges[k].strength(&self.gamma),
            core,
            mirror,
            (self.lattice.m(), self.lattice.n()),
        );
        self.wake.push_segments(core, mirror, &mut set);
        let mut ind = vec![[0.0; 3]; free];
        induced_velocities(&pts[..free], &set, &mut ind);
        for (v, u) in vel.iter_mut().zip(&ind) {
            *v = add(*v, *u);
        }
        vel
    }

    /// Loads on `force_edges` (net strengths `force_strengths`, positions `index_map` in
    /// `ring_grid_edges` order for the panel assignment), induced velocity at their midpoints from
    /// `all_edges` (bound, and for the steady mode the frozen wake) plus `wake_velocity` (unsteady,
    /// already computed at the same midpoints). `newest` is the newest wake row's Γ (unsteady).
    #[allow(clippy::too_many_arguments)]
    fn compute_loads(
        &mut self,
        force_edges: &[BoundEdge],
        force_strengths: &[f64],
        index_map: &[usize],
        all_edges: &[BoundEdge],
        all_strengths: &[f64],
        wake_velocity: Option<&[[f64; 3]]>,
        newest: &[f64],
    ) -> Result<()> {
        let (m, n) = (self.lattice.m(), self.lattice.n());
        let np = m * n;
        let cut = self.surface_core();
        let mirror = self.cfg.mirror_y0;
        // In the unsteady list the trailing edges' wake share is in wake_velocity already.
        let bound_strengths: Vec<f64> = (0..all_edges.len())
            .map(|k| {
                let mut s = all_strengths[k];
                if wake_velocity.is_some() && (m * n..(m + 1) * n).contains(&k) {
                    s -= newest[k - m * n];
                }
                s
            })
            .collect();
        let mids: Vec<[f64; 3]> = force_edges
            .iter()
            .map(|e| scale(add(e.a, e.b), 0.5))
            .collect();
        let mut vb = vec![[0.0; 3]; mids.len()];
        // A geometry held since the last step: Bᵀ Γ (B once per geometry) instead of the pairs.
        if wake_velocity.is_some()
            && self.bound_velocity.is_none()
            && self.steps_on_geometry >= 1
            && 3 * mids.len() * np * 8 <= BOUND_VELOCITY_MATRIX_BYTES
        {
            self.bound_velocity = Some(BoundVelocity::new(bound_velocity_matrix(
                &mids, all_edges, np, cut, mirror,
            )));
        }
        match (&self.bound_velocity, wake_velocity.is_some()) {
            (Some(b), true) => b.apply(&self.gamma, &mut vb),
            // A moving lattice (the unsteady list is its ring grid): the grid kernel.
            (None, true) if all_edges.len() == 2 * m * n + m + n => {
                RingGrid::new(&self.lattice, cut).induced_velocities(
                    default_path(),
                    &bound_strengths,
                    &mids,
                    mirror,
                    &mut vb,
                );
            }
            _ => {
                let mut set = SegmentSet::with_capacity(2 * all_edges.len());
                push_bound_chains(
                    &mut set,
                    all_edges,
                    |k| bound_strengths[k],
                    cut,
                    mirror,
                    (m, n),
                );
                induced_velocities(&mids, &set, &mut vb)
            }
        }
        let rho = self.cfg.density;
        let mut forces = vec![[0.0; 3]; np];
        for (k, e) in force_edges.iter().enumerate() {
            let panels = edge_panels(index_map[k], m, n);
            let mut vbody = [0.0; 3];
            for (p, w) in panels {
                vbody = add(vbody, scale(self.body_velocity[p], w));
            }
            let mut v = add(sub(self.freestream, vbody), vb[k]);
            if let Some(vw) = wake_velocity {
                v = add(v, vw[k]);
            }
            let f = kutta_joukowski(rho, force_strengths[k], v, e.a, e.b);
            for (p, w) in panels {
                if w != 0.0 {
                    forces[p] = add(forces[p], scale(f, w));
                }
            }
        }
        if wake_velocity.is_some() {
            let dt = self.cfg.dt;
            let order = self.cfg.dgamma_dt_order;
            for p in 0..np {
                let dg = dgamma_dt(
                    order,
                    self.history,
                    self.gamma[p],
                    self.gamma_prev[p],
                    self.gamma_prev2[p],
                    dt,
                );
                forces[p] = add(
                    forces[p],
                    scale(
                        self.lattice.normals()[p],
                        rho * dg * self.lattice.areas()[p],
                    ),
                );
            }
        }
        if forces.iter().flatten().any(|v| !v.is_finite()) {
            return Err(VlmError::NonFinite("panel forces"));
        }
        let q = 0.5 * rho * self.cfg.speed * self.cfg.speed;
        let s = self.reference_area();
        let c = self.reference_chord();
        let total = forces.iter().fold([0.0; 3], |a, f| add(a, *f));
        let my: f64 = forces
            .iter()
            .zip(&self.load_points)
            .map(|(f, p)| cross(*p, *f)[1])
            .sum();
        self.coefficients.cl = dot(total, self.lift_dir) / (q * s);
        self.coefficients.cd_forces = dot(total, self.drag_dir) / (q * s);
        self.coefficients.cmy = my / (q * s * c);
        self.panel_forces = forces;
        let _ = NONE;
        Ok(())
    }
}

/// The velocity at `mids` of the lattice's ring edges per unit ring circulation, stored transposed:
/// column `3k + d`, row r holds component d at `mids[k]` of ring r's edges (each edge `plus − minus`,
/// and its image with `mirror`), core `core` — so the bound-induced velocity at the midpoints is
/// `Bᵀ Γ` (K&P eq. 10.115 summed over each ring's four segments). One pairwise pass per geometry.
fn bound_velocity_matrix(
    mids: &[[f64; 3]],
    edges: &[BoundEdge],
    rings: usize,
    core: Core,
    mirror: bool,
) -> faer::Mat<f64> {
    use rayon::prelude::*;
    // Unit-strength segments in edge order (each image next to its edge); the normal-wash kernel
    // along x, y and z gives each pair's three components on the SIMD build.
    let per = if mirror { 2 } else { 1 };
    let mut segs = SegmentSet::with_capacity(per * edges.len());
    for e in edges {
        segs.push_indexed(e.a, e.b, 1.0, core);
        if mirror {
            segs.push_indexed(reflect_y(e.b), reflect_y(e.a), 1.0, core);
        }
    }
    let ns = segs.len();
    const BLOCK: usize = 16;
    // Per midpoint: the three components' rows over the rings, [d · rings + r].
    let cols: Vec<Vec<f64>> = mids
        .par_chunks(BLOCK)
        .flat_map_iter(|blk| {
            let nb = blk.len();
            let mut c = vec![vec![0.0; 3 * rings]; nb];
            let mut wash = vec![0.0; nb * ns];
            for d in 0..3 {
                let mut axis = [0.0; 3];
                axis[d] = 1.0;
                let normals = vec![axis; nb];
                crate::biot_savart::normal_wash(
                    crate::biot_savart::default_path(),
                    blk,
                    &normals,
                    &segs,
                    &mut wash,
                );
                for (ct, w) in c.iter_mut().zip(wash.chunks(ns)) {
                    let row = &mut ct[d * rings..(d + 1) * rings];
                    for (j, e) in edges.iter().enumerate() {
                        let mut v = w[per * j];
                        if mirror {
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
            }
            c
        })
        .collect();
    faer::Mat::from_fn(rings, 3 * mids.len(), |r, c| {
        cols[c / 3][(c % 3) * rings + r]
    })
}

/// Push the lattice's `edges` of nonzero strength (`strength(k)` for edge k) into `set`, ordered
/// into chains when they are the whole ring grid of an `(m, n)` lattice (spanwise rows as listed,
/// then the chordwise edges column by column: [`crate::lattice::ring_grid_chain_edges`]), and with
/// `mirror` their images after them in reverse order, so the kernels share each chain point's
/// distance ([`SegmentSet`]). Any other edge list keeps its order.
fn push_bound_chains(
    set: &mut SegmentSet,
    edges: &[BoundEdge],
    strength: impl Fn(usize) -> f64,
    core: Core,
    mirror: bool,
    (m, n): (usize, usize),
) {
    let spanwise = (m + 1) * n;
    let order: Vec<usize> = if edges.len() == spanwise + m * (n + 1) {
        (0..spanwise)
            .chain((0..=n).flat_map(|j| (0..m).map(move |i| spanwise + i * (n + 1) + j)))
            .collect()
    } else {
        (0..edges.len()).collect()
    };
    let g: Vec<f64> = order.iter().map(|&k| strength(k)).collect();
    for (&k, &s) in order.iter().zip(&g) {
        if s != 0.0 {
            set.push(edges[k].a, edges[k].b, s, core);
        }
    }
    if mirror {
        for (&k, &s) in order.iter().zip(&g).rev() {
            if s != 0.0 {
                set.push(reflect_y(edges[k].b), reflect_y(edges[k].a), s, core);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(m: usize, n: usize, c: f64, b: f64) -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for i in 0..=m {
            for j in 0..=n {
                let th = std::f64::consts::PI * j as f64 / n as f64;
                v.push([c * i as f64 / m as f64, -0.5 * b * th.cos(), 0.0]);
            }
        }
        v
    }

    /// A cantilever-like bending-torsion wave on a 13 × 30 plate: refinement on stale
    /// factorisations gives the circulations and loads of a fresh LU every step to round-off, with
    /// far fewer factorisations.
    #[test]
    fn refinement_on_a_stale_factorisation_equals_a_fresh_lu() {
        let (m, n) = (13, 30);
        let base = rect(m, n, 0.83, 0.83);
        let dt = 0.83 / 13.0 / 44.0;
        let mut cfg = FlowConfig::new(44.0, dt);
        cfg.wake_rows = 40;
        let mut fresh_cfg = cfg.clone();
        fresh_cfg.reuse_factorisation = false;
        let mut reuse = UnsteadyVlm::new(m, n, &base, cfg).unwrap();
        let mut fresh = UnsteadyVlm::new(m, n, &base, fresh_cfg).unwrap();
        reuse.solve_steady().unwrap();
        fresh.solve_steady().unwrap();
        let steps = 60;
        for k in 1..=steps {
            let t = k as f64 * dt;
            let amp = 0.03 * (2.0 * std::f64::consts::PI * 5.0 * t).sin();
            let corners: Vec<[f64; 3]> = base
                .iter()
                .map(|p| {
                    let eta = (p[1] / 0.83 + 0.5).powi(2);
                    [p[0], p[1], amp * eta * (1.0 + 0.5 * (p[0] - 0.4))]
                })
                .collect();
            reuse.update_geometry(&corners, None).unwrap();
            fresh.update_geometry(&corners, None).unwrap();
            reuse.step().unwrap();
            fresh.step().unwrap();
            let gmax = fresh.gamma().iter().fold(0.0f64, |a, g| a.max(g.abs()));
            for (a, b) in reuse.gamma().iter().zip(fresh.gamma()) {
                assert!((a - b).abs() <= 1e-11 * gmax, "step {k}: {a} {b}");
            }
            let (ca, cb) = (reuse.coefficients(), fresh.coefficients());
            assert!((ca.cl - cb.cl).abs() <= 1e-11 * cb.cl.abs().max(1e-3));
        }
        assert_eq!(fresh.factorisations(), steps + 1);
        assert!(
            reuse.factorisations() < steps / 4,
            "{} factorisations",
            reuse.factorisations()
        );
        assert!(reuse.refinement_sweeps() > 0);
    }

    /// The bound-velocity matrix of a rigid geometry times Γ equals the pairwise sum over the
    /// bound segments at their midpoints (cut-off and smoothed cores, with and without the image),
    /// to 1e-13 of the largest velocity.
    #[test]
    fn bound_velocity_matrix_equals_the_pairwise_sum() {
        let (m, n) = (5, 9);
        let corners: Vec<[f64; 3]> = rect(m, n, 0.4, 1.1)
            .into_iter()
            .map(|p| [p[0], p[1] + 0.6, 0.02 * p[0] * p[1]])
            .collect();
        let lattice = Lattice::new(m, n, &corners).unwrap();
        let edges = bound_edges(&lattice, None);
        let gamma: Vec<f64> = (0..m * n).map(|k| 1.0 + (0.7 * k as f64).sin()).collect();
        let mids: Vec<[f64; 3]> = edges.iter().map(|e| scale(add(e.a, e.b), 0.5)).collect();
        for (core, mirror) in [
            (Core::CutOff { radius: 1e-9 }, false),
            (Core::Smoothed { radius: 0.01 }, true),
        ] {
            let mut set = SegmentSet::new();
            push_bound_chains(
                &mut set,
                &edges,
                |k| edges[k].strength(&gamma),
                core,
                mirror,
                (m, n),
            );
            let mut direct = vec![[0.0; 3]; mids.len()];
            induced_velocities(&mids, &set, &mut direct);
            let b = bound_velocity_matrix(&mids, &edges, m * n, core, mirror);
            let scale_ref = direct.iter().map(|v| norm(*v)).fold(0.0, f64::max);
            for (k, u) in direct.iter().enumerate() {
                for d in 0..3 {
                    let bg: f64 = (0..m * n).map(|r| b[(r, 3 * k + d)] * gamma[r]).sum();
                    assert!(
                        (bg - u[d]).abs() <= 1e-13 * scale_ref,
                        "{k} {d}: {bg} {}",
                        u[d]
                    );
                }
            }
        }
    }

    /// On a lattice in a plane z = const the in-plane components of `B` are exactly zero, so only
    /// the normal one is kept, and `Bᵀ Γ` is the full product's velocity to round-off; a curved
    /// lattice keeps all three.
    #[test]
    fn a_flat_lattice_keeps_only_the_normal_bound_velocity() {
        let (m, n) = (5, 9);
        for (flat, camber) in [(true, 0.0), (false, 0.02)] {
            let corners: Vec<[f64; 3]> = rect(m, n, 0.4, 1.1)
                .into_iter()
                .map(|p| [p[0], p[1] + 0.6, 0.3 + camber * p[0] * p[1]])
                .collect();
            let lattice = Lattice::new(m, n, &corners).unwrap();
            let edges = bound_edges(&lattice, None);
            let gamma: Vec<f64> = (0..m * n).map(|k| 1.0 + (0.7 * k as f64).sin()).collect();
            let mids: Vec<[f64; 3]> = edges.iter().map(|e| scale(add(e.a, e.b), 0.5)).collect();
            let full =
                bound_velocity_matrix(&mids, &edges, m * n, Core::CutOff { radius: 1e-9 }, true);
            let product: Vec<[f64; 3]> = (0..mids.len())
                .map(|k| {
                    [0, 1, 2].map(|d| (0..m * n).map(|r| full[(r, 3 * k + d)] * gamma[r]).sum())
                })
                .collect();
            let b = BoundVelocity::new(full);
            assert_eq!(matches!(b, BoundVelocity::Normal(_)), flat);
            let mut v = vec![[0.0; 3]; mids.len()];
            b.apply(&gamma, &mut v);
            let scale_ref = product.iter().map(|u| norm(*u)).fold(0.0, f64::max);
            assert!(scale_ref > 0.0);
            for (u, w) in v.iter().zip(&product) {
                for d in 0..3 {
                    assert!((u[d] - w[d]).abs() <= 1e-14 * scale_ref, "{u:?} {w:?}");
                }
            }
        }
    }

    #[test]
    fn steady_rectangular_wing_lift_is_plausible() {
        let (m, n) = (6, 24);
        let mut cfg = FlowConfig::new(10.0, 1.0 / 60.0);
        cfg.alpha_deg = 5.0;
        let mut vlm = UnsteadyVlm::new(m, n, &rect(m, n, 1.0, 8.0), cfg).unwrap();
        vlm.solve_steady().unwrap();
        let c = vlm.coefficients();
        let cla = c.cl / 5f64.to_radians();
        // Helmbold AR 8: 4.906; a rectangular lattice gives a few % less.
        assert!(cla > 4.5 && cla < 4.95, "{cla}");
        // Induced drag near C_L²/(π AR e); e tends to ≈ 0.98 under spanwise refinement (1.01 at
        // this coarse N); the Trefftz-plane and the panel-force values agree.
        let ideal = c.cl * c.cl / (std::f64::consts::PI * 8.0);
        assert!(
            c.cdi > 0.95 * ideal && c.cdi < 1.1 * ideal,
            "{} {}",
            c.cdi,
            ideal
        );
        assert!(
            (c.cd_forces - c.cdi).abs() < 0.01 * c.cdi,
            "{} {}",
            c.cd_forces,
            c.cdi
        );
        // Moment about the leading edge ≈ −C_L/4 (lift near the quarter chord).
        assert!(
            (c.cmy + 0.25 * c.cl).abs() < 0.03 * c.cl,
            "{} {}",
            c.cmy,
            c.cl
        );
    }

    #[test]
    fn impulsive_start_approaches_steady_and_reuses_the_factorisation() {
        let (m, n) = (4, 12);
        let corners = rect(m, n, 1.0, 6.0);
        let mut cfg = FlowConfig::new(10.0, 0.25 / 10.0);
        cfg.alpha_deg = 5.0;
        cfg.wake_rows = 200;
        let mut steady = UnsteadyVlm::new(m, n, &corners, cfg.clone()).unwrap();
        steady.solve_steady().unwrap();
        let mut vlm = UnsteadyVlm::new(m, n, &corners, cfg).unwrap();
        let mut cl = Vec::new();
        for _ in 0..160 {
            vlm.update_geometry(&corners, None).unwrap();
            vlm.step().unwrap();
            cl.push(vlm.coefficients().cl);
        }
        assert_eq!(vlm.factorisations(), 1);
        let last = *cl.last().unwrap();
        let cl_inf = steady.coefficients().cl;
        assert!((last - cl_inf).abs() < 0.02 * cl_inf, "{last} {cl_inf}");
        // Monotone rise after the start-up transient.
        assert!(cl[20] < cl[60] && cl[60] < cl[150]);
    }

    /// The fast-load option (wake velocity taken at the collocation points) changes C_L little on a
    /// flat wing: the wake's velocity varies slowly over a panel.
    #[test]
    fn fast_loads_agree_with_exact_loads() {
        let (m, n) = (8, 16);
        let corners = rect(m, n, 0.3, 0.3);
        let mut cfg = FlowConfig::new(20.0, 0.3 / 8.0 / 20.0);
        cfg.alpha_deg = 5.0;
        let mut exact = UnsteadyVlm::new(m, n, &corners, cfg.clone()).unwrap();
        cfg.wake_velocity_at_collocation = true;
        let mut fast = UnsteadyVlm::new(m, n, &corners, cfg).unwrap();
        let mut worst = 0.0f64;
        for k in 0..80 {
            exact.step().unwrap();
            fast.step().unwrap();
            let (a, b) = (exact.coefficients().cl, fast.coefficients().cl);
            if k >= 5 {
                worst = worst.max((a / b - 1.0).abs());
            }
        }
        eprintln!("fast vs exact C_L: worst relative difference {worst:.2e}");
        assert!(worst < 5e-3, "{worst}");
    }

    #[test]
    fn invalid_settings_are_typed_errors() {
        let c = rect(1, 1, 1.0, 1.0);
        let mut cfg = FlowConfig::new(10.0, 0.1);
        cfg.wake_rows = 0;
        assert!(matches!(
            UnsteadyVlm::new(1, 1, &c, cfg),
            Err(VlmError::Value {
                name: "wake_rows",
                ..
            })
        ));
        assert!(matches!(
            UnsteadyVlm::new(1, 1, &c, FlowConfig::new(-1.0, 0.1)),
            Err(VlmError::Value { name: "speed", value, .. }) if value == -1.0
        ));
        let mut vlm = UnsteadyVlm::new(1, 1, &c, FlowConfig::new(1.0, 0.1)).unwrap();
        assert!(matches!(
            vlm.update_geometry(&c, Some(&[[0.0; 3]; 2])),
            Err(VlmError::Shape { .. })
        ));
    }
}
