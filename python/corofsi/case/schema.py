"""The case schema: one frozen dataclass per table of the case file (``shared/CASES.md``), with units and
defaults in the field docs, and :class:`Case`, the validated whole. Build one with
:func:`corofsi.case.load_case`; the dataclasses themselves do not validate."""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from corofsi.case.loads import LoadSet, MonitorInterpolation
from corofsi.case.values import _show
from corofsi.errors import CaseError, CorofsiError
from corofsi.mesh import NODE_TOLERANCE, PLANFORM_EDGES, Location, PlateMesh

if TYPE_CHECKING:
    from corofsi.structure import Section, ShellModel

__all__ = [
    "ANALYSIS_TYPES",
    "DOF_NAMES",
    "EDGES",
    "NODE_TOLERANCE",
    "AeroAnalysis",
    "AeroelasticAnalysis",
    "Analysis",
    "Case",
    "DynamicAnalysis",
    "Fix",
    "FixedPointLoad",
    "Flow",
    "FlutterAnalysis",
    "InitialCondition",
    "Loads",
    "ModalAnalysis",
    "Monitor",
    "Motion",
    "Output",
    "PointLoad",
    "Resources",
    "PressureLoad",
    "StaticAeroelasticAnalysis",
    "StaticAnalysis",
    "Structure",
    "SweepAnalysis",
    "Wing",
]

DOF_NAMES: tuple[str, ...] = ("u", "v", "w", "rx", "ry", "rz")
EDGES: tuple[str, ...] = ("xmin", "xmax", "ymin", "ymax", *PLANFORM_EDGES)
ANALYSIS_TYPES: tuple[str, ...] = (
    "static",
    "modal",
    "dynamic",
    "aeroelastic",
    "sweep",
    "aero",
    "flutter",
    "static_aeroelastic",
)
INTEGRATORS: tuple[str, ...] = ("energy-conserving", "newmark", "linear-newmark")
COUPLINGS: tuple[str, ...] = ("iss", "css")
TANGENTS: tuple[str, ...] = ("full", "modified")
WAKE_VELOCITIES: tuple[str, ...] = ("auto", "collocation", "midpoints")
TIME_FUNCTIONS: tuple[str, ...] = ("step", "ramp", "impulse")
MODELS: tuple[str, ...] = ("linear", "corotational")
PLANFORMS: tuple[str, ...] = ("rectangle", "elliptic", "tapered")
PLATE_PLANFORMS: tuple[str, ...] = ("rectangle", "tapered")
SPACINGS: tuple[str, ...] = ("uniform", "cosine")
MOTIONS: tuple[str, ...] = ("plunge", "pitch")
RELAXATIONS: tuple[str, ...] = ("none", "aitken")
Scheme = Literal["energy-conserving", "newmark", "linear-newmark"]
"""A ``corofsi.nonlinear.Dynamics`` scheme."""
STRUCTURE_LOADS: tuple[str, ...] = ("trapezoidal", "half-step")
SURFACES: tuple[str, ...] = ("auto", "deformed", "transpiration")


_INTERNAL = {"internal": True}

MAX_LENGTH = 1.0e4
"""m: the largest length or coordinate a case may give (a 10 km plate or wing; larger ones are typing
errors, and squares of 1e308 m overflow the geometry)."""
MIN_LENGTH = 1.0e-6
"""m: the smallest plate or wing dimension (a micron; smaller ones underflow the geometry)."""
MAX_COUNT = 10**7
"""The largest count a case may give (elements, panels, rows, steps between files); whether the run it
implies fits in memory and time is checked separately (:mod:`corofsi.case.resources`)."""
DEFAULT_AMPLITUDE = 0.01
"""m: the largest translation of an initial mode shape when ``initial.amplitude`` is not given."""
MAX_FORCE = 1.0e15
"""N, Pa, N m: the largest load magnitude."""


def key(
    default: Any = MISSING,
    *,
    factory: Any = None,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    abs_le: float | None = None,
    choices: tuple[str, ...] | None = None,
    auto: bool = False,
) -> Any:
    """A case key: its default and its constraints, written once (the parser reads both from here).
    ``auto``: the key also takes ``"auto"``, resolved by :mod:`corofsi.case.resolve`."""
    rule = {
        name: value
        for name, value in (
            ("gt", gt),
            ("ge", ge),
            ("lt", lt),
            ("le", le),
            ("abs_le", abs_le),
            ("choices", choices),
        )
        if value is not None
    }
    if auto:
        rule["auto"] = True
    if factory is not None:
        return field(default_factory=factory, metadata=rule)
    if default is MISSING:
        return field(metadata=rule)
    return field(default=default, metadata=rule)


@dataclass(frozen=True, kw_only=True)
class Fix:
    """One ``[[structure.fix]]``: the DOFs ``dofs`` held at zero on an ``edge``, a node ``at``, or a node
    ``set`` of the mesh file (exactly one of the three)."""

    dofs: tuple[str, ...]
    """Subset of u v w rx ry rz (translations along, rotations about, x y z)."""
    edge: str | None = key(None, choices=EDGES)
    """``xmin`` | ``xmax`` | ``ymin`` | ``ymax`` (bounding box) | ``root`` | ``tip`` | ``leading_edge`` |
    ``trailing_edge`` (the planform's, on every plate; ``corofsi.mesh``)."""
    at: tuple[float, ...] | None = key(None, abs_le=MAX_LENGTH)
    """[x, y] (or [x, y, z]) m; must lie on a node within 1e-9 m."""
    set: str | None = None
    """Name of a node set of the mesh file."""
    nodes: tuple[int, ...] = field(default=(), metadata=_INTERNAL, repr=False, compare=False)
    """The resolved node indices."""


@dataclass(frozen=True, kw_only=True)
class Structure:
    """``[structure]``: the plate, its material and supports."""

    thickness: float = key(gt=0, ge=MIN_LENGTH, le=MAX_LENGTH)
    """Plate thickness h, m (> 0)."""
    E: float = key(gt=0, le=1e13)
    """Young's modulus, Pa (> 0)."""
    nu: float = key(gt=-1, lt=0.5)
    """Poisson's ratio, in (-1, 0.5)."""
    rho: float = key(gt=0, le=1e6)
    """Density, kg/m^3 (> 0)."""
    model: str = key("linear", choices=MODELS)
    """``"linear"`` | ``"corotational"`` (geometrically nonlinear, Crisfield)."""
    rayleigh: tuple[float, float] = key((0.0, 0.0), ge=0, le=1e6)
    """Damping C = a M + b K: (a 1/s, b s), dynamic analyses."""
    drilling_factor: float = key(1e-3, gt=0, le=1e6)
    """Drilling spring k = factor · G · h · A_e (> 0)."""
    lumped_mass: bool = False
    """Lumped instead of consistent mass (modal, dynamic)."""
    length_x: float | None = key(None, gt=0, ge=MIN_LENGTH, le=MAX_LENGTH)
    """Rectangle generator: chordwise length, m."""
    length_y: float | None = key(None, gt=0, ge=MIN_LENGTH, le=MAX_LENGTH)
    """Rectangle generator: spanwise length, m."""
    nx: int | None = key(None, ge=1, le=MAX_COUNT)
    """Rectangle generator: elements along x (>= 1)."""
    ny: int | None = key(None, ge=1, le=MAX_COUNT)
    """Rectangle or tapered generator: elements along y (>= 1)."""
    planform: str = key("rectangle", choices=PLATE_PLANFORMS)
    """Generator: ``"rectangle"`` (length_x x length_y) | ``"tapered"`` (root_chord, tip_chord, span,
    sweep_deg: a trapezoid, ``corofsi.mesh.tapered_mesh``). Extension of CASES.md's contract keys."""
    root_chord: float | None = key(None, gt=0, ge=MIN_LENGTH, le=MAX_LENGTH)
    """Tapered generator: chord on the root y = 0, m (> 0)."""
    tip_chord: float | None = key(None, ge=0, le=MAX_LENGTH)
    """Tapered generator: chord on the tip y = span, m (> 0; 0, a pointed delta, is refused with the
    reason: crop it, see ``corofsi.mesh.tapered_mesh``)."""
    span: float | None = key(None, gt=0, ge=MIN_LENGTH, le=MAX_LENGTH)
    """Tapered generator: root-to-tip distance, m (> 0)."""
    sweep_deg: float | None = key(0.0, gt=-80, lt=80)
    """Tapered generator: leading-edge sweep, degrees, negative forward (the tip's leading edge at
    x = span · tan(sweep))."""
    mesh_file: Path | None = None
    """``mesh = "file"``: a quad mesh meshio reads, resolved against the case file's directory."""
    fix: tuple[Fix, ...] = ()
    mesh: PlateMesh = field(metadata=_INTERNAL, repr=False, compare=False)
    """The generated or read mesh."""

    @property
    def n_nodes(self) -> int:
        return self.mesh.n_nodes

    def section(self) -> Section:
        """The :class:`corofsi.structure.Section` of this plate."""
        from corofsi.structure import Section

        return Section(thickness=self.thickness, E=self.E, nu=self.nu, rho=self.rho)

    def fixed_mask(self) -> NDArray[np.bool_]:
        """(n_nodes, 6) bool: True where a DOF is fixed (held at zero)."""
        mask = np.zeros((self.n_nodes, 6), dtype=bool)
        for f in self.fix:
            cols = np.array([DOF_NAMES.index(d) for d in f.dofs], dtype=np.int64)
            mask[np.ix_(np.asarray(f.nodes, dtype=np.int64), cols)] = True
        return mask

    def build_model(self) -> ShellModel:
        """The :class:`corofsi.structure.ShellModel` with the supports applied."""
        from corofsi.structure import ShellModel

        return ShellModel(
            self.mesh.nodes,
            self.mesh.elements,
            self.section(),
            fixed=self.fixed_mask(),
            drilling_factor=self.drilling_factor,
        )


def _time_factor(kind: str, t: float | None, t_ramp: float | None, t_pulse: float | None) -> float:
    if t is None or kind == "step":
        return 1.0 if t is None or t >= 0 else 0.0
    if kind == "ramp":
        assert t_ramp is not None
        return float(min(max(t / t_ramp, 0.0), 1.0))
    assert t_pulse is not None
    return 1.0 if 0.0 <= t < t_pulse else 0.0


@dataclass(frozen=True, kw_only=True)
class PressureLoad:
    """``[[loads.pressure]]``: uniform pressure on the whole plate, acting along +z (dead) or along the
    current normal (``follower``)."""

    value: float = key(abs_le=MAX_FORCE)
    """Pa."""
    follower: bool = False
    time: str = key("step", choices=TIME_FUNCTIONS)
    """Dynamic analyses: ``"step"`` (on from t = 0), ``"ramp"`` (linear from 0 at t = 0 to full at
    ``t_ramp``), ``"impulse"`` (on for 0 <= t < ``t_pulse``)."""
    t_ramp: float | None = key(None, gt=0, le=1e9)
    """s (``time = "ramp"``)."""
    t_pulse: float | None = key(None, gt=0, le=1e9)
    """s (``time = "impulse"``)."""

    def factor(self, t: float | None) -> float:
        """Load factor at time t (s); ``None`` (statics) gives 1."""
        return _time_factor(self.time, t, self.t_ramp, self.t_pulse)


@dataclass(frozen=True, kw_only=True)
class PointLoad:
    """``[[loads.point]]``: a force and moment at a point of the plate (off-node points are distributed
    to the element's nodes with the shape functions)."""

    at: tuple[float, ...] = key(abs_le=MAX_LENGTH)
    """[x, y] (or [x, y, z]) m."""
    force: tuple[float, float, float] = key((0.0, 0.0, 0.0), abs_le=MAX_FORCE)
    """N, global axes."""
    moment: tuple[float, float, float] = key((0.0, 0.0, 0.0), abs_le=MAX_FORCE)
    """N m, global axes."""
    time: str = key("step", choices=TIME_FUNCTIONS)
    """As for pressure."""
    t_ramp: float | None = key(None, gt=0, le=1e9)
    t_pulse: float | None = key(None, gt=0, le=1e9)
    location: Location = field(metadata=_INTERNAL, repr=False, compare=False)

    def factor(self, t: float | None) -> float:
        return _time_factor(self.time, t, self.t_ramp, self.t_pulse)


@dataclass(frozen=True, kw_only=True)
class FixedPointLoad:
    """``[[loads.fixed_point]]``: the paper's eq. 17 force — constant magnitude on a node, always
    directed from the node's current position towards a fixed point (a cable to an anchor)."""

    at: tuple[float, ...] = key(abs_le=MAX_LENGTH)
    """The loaded node, [x, y] (or [x, y, z]) m; must lie on a node within 1e-9 m."""
    magnitude: float = key(abs_le=MAX_FORCE)
    """N."""
    target: tuple[float, float, float] = key(abs_le=MAX_LENGTH)
    """The fixed point, m."""
    time: str = key("step", choices=TIME_FUNCTIONS)
    t_ramp: float | None = key(None, gt=0, le=1e9)
    t_pulse: float | None = key(None, gt=0, le=1e9)
    node: int = field(default=-1, metadata=_INTERNAL, compare=False)

    def factor(self, t: float | None) -> float:
        return _time_factor(self.time, t, self.t_ramp, self.t_pulse)


@dataclass(frozen=True, kw_only=True)
class Loads:
    """``[loads]``."""

    pressure: tuple[PressureLoad, ...] = ()
    point: tuple[PointLoad, ...] = ()
    fixed_point: tuple[FixedPointLoad, ...] = ()
    gravity: tuple[float, float, float] | None = key(None, abs_le=1e6)
    """Body acceleration, m/s^2 (e.g. [0, 0, -9.81]); applied as M·g (a dead load, always on)."""

    @property
    def any(self) -> bool:
        return bool(self.pressure or self.point or self.fixed_point or self.gravity)


@dataclass(frozen=True, kw_only=True)
class Monitor:
    """``[[monitor]]``: a point whose displacements are recorded (interpolated off-node)."""

    at: tuple[float, ...] = key(abs_le=MAX_LENGTH)
    """[x, y] (or [x, y, z]) m."""
    name: str = ""
    """Label in plots and histories (default: the coordinates)."""
    location: Location = field(metadata=_INTERNAL, repr=False, compare=False)

    @property
    def label(self) -> str:
        return self.name or "(" + ", ".join(f"{c:g}" for c in self.at) + ")"


@dataclass(frozen=True, kw_only=True)
class InitialCondition:
    """``analysis.initial``: start from the static solution of the loads (then released, except gravity),
    or from mode shapes scaled so each one's largest translation is its amplitude."""

    static_load: bool = False
    mode: tuple[int, ...] = key((), ge=1, le=10_000)
    """Mode numbers, 1-based (``mode = 2`` or ``mode = [1, 2]``)."""
    amplitude: tuple[float, ...] = key((), abs_le=MAX_LENGTH)
    """m (or m/s with ``velocity``), one per mode [0.01]."""
    velocity: bool = False
    """The scaled mode shapes are an initial velocity instead of a displacement."""


@dataclass(frozen=True, kw_only=True)
class StaticAnalysis:
    """``type = "static"``."""

    type: str = "static"
    load_steps: int = key(10, ge=1, le=MAX_COUNT)
    """Corotational model: load increments."""
    tolerance: float = key(1e-8, gt=0, lt=1)
    """Relative residual of Newton-Raphson."""
    max_iterations: int = key(30, ge=1, le=100_000)
    """Per load step."""
    arc_length: bool = False
    """Cylindrical arc-length instead of load control (snap-through)."""


@dataclass(frozen=True, kw_only=True)
class ModalAnalysis:
    """``type = "modal"``."""

    type: str = "modal"
    modes: int = key(6, ge=1, le=10_000)
    """Number of modes (lowest frequencies)."""


@dataclass(frozen=True, kw_only=True)
class DynamicAnalysis:
    """``type = "dynamic"``."""

    type: str = "dynamic"
    integrator: str = key("energy-conserving", choices=INTEGRATORS)
    """``"energy-conserving"`` (paper eqs. 4–14) | ``"newmark"`` | ``"linear-newmark"``."""
    dt: float = key(gt=0, le=1e6)
    """Time step, s (> 0)."""
    t_end: float = key(gt=0, le=1e9)
    """End time, s (> 0)."""
    initial: InitialCondition | None = None
    tolerance: float = key(1e-8, gt=0, lt=1)
    max_iterations: int = key(30, ge=1, le=100_000)
    tangent: str = key("full", choices=TANGENTS)
    """Energy-conserving corrector: ``"full"`` Newton (paper eq. 13 refactorised every iteration) |
    ``"modified"`` (the factorised tangent of an earlier step kept, its iterations Anderson-accelerated;
    the same converged steps, fewer factorisations). Extension of CASES.md."""

    @property
    def steps(self) -> int:
        """Number of steps: t_end / dt rounded up (a ratio within 1e-9 of an integer is that integer)."""
        return max(1, math.ceil(self.t_end / self.dt - 1e-9))


@dataclass(frozen=True, kw_only=True)
class AeroelasticAnalysis:
    """``type = "aeroelastic"``: the plate in the flow of ``[flow]``, marched in time."""

    type: str = "aeroelastic"
    coupling: str = key("iss", choices=COUPLINGS)
    """``"iss"`` (improved serial staggered, paper eqs. 15–16) | ``"css"`` (conventional)."""
    integrator: str = key("energy-conserving", choices=INTEGRATORS)
    dt: float | str = key("auto", gt=0, le=1e6, auto=True)
    """s, or ``"auto"`` = chordwise panel length / speed (resolved when the case is read)."""
    t_end: float = key(gt=0, le=1e9)
    """s."""
    initial: InitialCondition = field(
        default_factory=lambda: InitialCondition(mode=(1,), amplitude=(DEFAULT_AMPLITUDE,))
    )
    tolerance: float = key(1e-8, gt=0, lt=1)
    max_iterations: int = key(30, ge=1, le=100_000)
    tangent: str = key("modified", choices=TANGENTS)
    """Energy-conserving corrector: ``"modified"`` Newton (default here: the small-amplitude coupled runs
    converge in the same steps with a tangent kept over many steps) | ``"full"``. Extension of CASES.md."""
    modes: int = key(4, ge=1, le=10_000)
    """Modes tracked by the modal projection and the damping fit."""
    subiterations: int = key(1, ge=1, le=1000)
    """Fluid–structure iterations per step (1 = plain staggering)."""
    relaxation: str = key("none", choices=RELAXATIONS)
    """``"none"`` | ``"aitken"`` (with subiterations > 1)."""
    static_preload: bool = False
    """Start from the static aeroelastic equilibrium (steady aerodynamic loads plus the case's dead loads)
    before exciting the modes; the parser's default is true when the case has ``[loads]`` (gravity, dead
    pressure, point loads: the plate starts at rest on its static deflection, not released from flat)."""
    divergence_limit: float | None = key(None, gt=0, le=MAX_LENGTH)
    """m: stop with response "divergent" when |w| exceeds it (None when read: half the plate's largest
    side, resolved when the case is read)."""
    structure_substeps: int = key(1, ge=1, le=1000)
    """Structural steps per coupled step (sub-cycling under one aerodynamic load,
    :class:`corofsi.coupling.iss.AeroelasticCoupling`); 1 is the paper's scheme. Extension of CASES.md."""
    structure_load: str = key("trapezoidal", choices=STRUCTURE_LOADS)
    """When a mid-point (energy-conserving) structure takes the aerodynamic load: ``"trapezoidal"``
    (the mean of the step's end loads, so corotational runs are discretised like the linear-Newmark runs
    that fixed the paper plate, docs/paper_case.md) | ``"half-step"`` (the literal scheme). Extension of
    CASES.md."""


@dataclass(frozen=True, kw_only=True)
class SweepAnalysis(AeroelasticAnalysis):
    """``type = "sweep"``: one aeroelastic analysis per speed."""

    type: str = "sweep"
    speeds: tuple[float, ...] = key(gt=0, ge=1e-3, le=1e4)
    """m/s, ascending."""
    workers: int = key(0, ge=0, le=4096)
    """Parallel processes (0: one per CPU core)."""


FLUTTER_METHODS: tuple[str, ...] = ("continuous", "discrete")


@dataclass(frozen=True, kw_only=True)
class FlutterAnalysis:
    """``type = "flutter"``: linear aeroelastic stability of the plate in ``[flow]`` (no ``speed``), no time
    march (``corofsi.flutter``): the eigenvalues of every retained mode at each speed, the flutter crossing
    and the divergence speed."""

    type: str = "flutter"
    speeds: tuple[float, ...] = key(gt=0, ge=1e-3, le=1e4)
    """m/s, ascending: the eigenvalues are reported at each."""
    speed_range: tuple[float, float] | None = key(None, gt=0, ge=1e-3, le=1e4)
    """m/s: the flutter crossing and the divergence speed are searched for inside it (None: from the lowest
    to the highest of ``speeds``); the branches are tracked on a grid of at least 20 steps across it."""
    modes: int = key(8, ge=1, le=10_000)
    """Structural modes retained (the size of the eigenproblem)."""
    method: str = key("continuous", choices=FLUTTER_METHODS)
    """``"continuous"`` (no time-step error: the wake convected analytically, dGamma/dt = s Gamma) |
    ``"discrete"`` (the discrete-time system the time march integrates, dt = dx / V)."""
    coupling: str = key("iss", choices=COUPLINGS)
    """Discrete: the staggering of the march it reproduces, ``"iss"`` | ``"css"``. Extension of CASES.md."""
    structure_load: str = key("trapezoidal", choices=STRUCTURE_LOADS)
    """Discrete: where the staggered load F_{n+1/2} acts, ``"trapezoidal"`` (at t_{n+1}: Newmark, and the
    corotational march's default) | ``"half-step"`` (mid-step). Extension of CASES.md."""
    dt_refinement: int = key(1, ge=1, le=1024)
    """Discrete: dt = dx / (V dt_refinement) (1: the march's rule); the wake keeps its length in metres.
    Extension of CASES.md (convergence studies)."""
    wake_refinement: int = key(8, ge=1, le=1024)
    """Continuous: the first wake ring is dx / wake_refinement long (dx the chordwise panel length).
    Extension of CASES.md (convergence studies; docs/flutter.md)."""
    wake_stretch: float = key(0.1, ge=0, lt=1)
    """Continuous: each wake ring is (1 + wake_stretch) times longer than the one before, up to two panel
    lengths (0: uniform rings). Extension of CASES.md (docs/flutter.md)."""
    lattice_extrapolation: bool | None = key(None)
    """Solve on the ``[flow]`` lattice and on the one twice as fine both ways and report the first-order
    Richardson extrapolation of eigenvalues, flutter and divergence speeds (the lattice error is first
    order: docs/flutter.md). None: true for ``"continuous"`` (the converged answer by default),
    false for ``"discrete"`` (which reproduces the time march on its own lattice). Extension of CASES.md."""

    @property
    def extrapolates(self) -> bool:
        """Whether the lattice is extrapolated (``lattice_extrapolation``, its default resolved)."""
        if self.lattice_extrapolation is None:
            return self.method == "continuous"
        return self.lattice_extrapolation


@dataclass(frozen=True, kw_only=True)
class Motion:
    """``analysis.motion`` of an unsteady aero analysis: harmonic plunge (amplitude m) or pitch
    (amplitude degrees, about x = pitch_axis · chord)."""

    kind: str = key(choices=MOTIONS)
    amplitude: float = key(abs_le=MAX_LENGTH)
    frequency_hz: float = key(gt=0, le=1e6)
    pitch_axis: float = key(0.25, abs_le=100.0)
    """Fraction of the chord from the leading edge."""


@dataclass(frozen=True, kw_only=True)
class AeroAnalysis:
    """``type = "aero"``: a rigid wing (``[wing]``) in the flow."""

    type: str = "aero"
    steady: bool = True
    t_end: float | None = key(None, gt=0, le=1e9)
    """s (unsteady: this or ``steps``)."""
    steps: int | None = key(None, ge=1, le=MAX_COUNT)
    """Unsteady: the number of steps (from ``t_end`` when that is given: t_end / dt rounded)."""
    dt: float | str = key("auto", gt=0, le=1e6, auto=True)
    """s, or ``"auto"`` = the mean chordwise panel length / speed (resolved when the case is read)."""
    motion: Motion | None = None

    @property
    def n_steps(self) -> int:
        """Unsteady runs: ``steps``, or t_end / dt rounded to the nearest integer (at least 1)."""
        if self.steps is not None:
            return self.steps
        if self.t_end is None or not isinstance(self.dt, float):
            raise CaseError("analysis: an unsteady aero run needs t_end (and a resolved dt) or steps")
        return max(1, int(round(self.t_end / self.dt)))


@dataclass(frozen=True, kw_only=True)
class StaticAeroelasticAnalysis:
    """``type = "static_aeroelastic"``: the steady equilibrium of the plate under its own steady lift
    (the flow solved on the deformed surface) plus any dead ``[loads]``, at ``flow.speed``
    (:mod:`corofsi.coupling.equilibrium`)."""

    type: str = "static_aeroelastic"
    tolerance: float = key(1e-8, gt=0, lt=1)
    """Relative change of the interface displacement between iterations at convergence."""
    max_iterations: int = key(100, ge=1, le=100_000)
    """Fluid-structure iterations."""
    relaxation: str = key("aitken", choices=RELAXATIONS)
    """``"aitken"`` (dynamic relaxation of the fixed point) | ``"none"`` (plain fixed point)."""
    load_steps: int = key(1, ge=1, le=MAX_COUNT)
    """Corotational structure: load steps of each structural solve (retried in four times as many when
    one fails)."""
    stability: bool = True
    """Estimate the dominant eigenvalue mu of the linearised load feedback at the equilibrium (Arnoldi):
    mu >= 1 means past divergence (status "diverged"); V / sqrt(mu) estimates the divergence speed."""


Analysis = (
    StaticAnalysis
    | ModalAnalysis
    | DynamicAnalysis
    | AeroelasticAnalysis
    | SweepAnalysis
    | AeroAnalysis
    | StaticAeroelasticAnalysis
    | FlutterAnalysis
)
A = TypeVar(
    "A",
    StaticAnalysis,
    ModalAnalysis,
    DynamicAnalysis,
    AeroelasticAnalysis,
    SweepAnalysis,
    AeroAnalysis,
    StaticAeroelasticAnalysis,
    FlutterAnalysis,
)


@dataclass(frozen=True, kw_only=True)
class Flow:
    """``[flow]``: the free stream and the vortex lattice."""

    speed: float | None = key(None, gt=0, ge=1e-3, le=1e4)
    """Free-stream speed V, m/s (> 0)."""
    density: float = key(1.225, gt=0, le=1e4)
    """kg/m^3."""
    alpha_deg: float = key(0.0, gt=-90, lt=90)
    """Angle of attack, degrees (in (-90, 90))."""
    panels_x: int = key(13, ge=1, le=MAX_COUNT)
    """Chordwise panels."""
    panels_y: int = key(30, ge=1, le=MAX_COUNT)
    """Spanwise panels."""
    spacing_y: str = key("uniform", choices=SPACINGS)
    """``"uniform"`` | ``"cosine"``."""
    wake_rows: int | str = key("auto", ge=1, le=MAX_COUNT, auto=True)
    """Rows kept in the wake; ``"auto"`` = enough for 20 chords (:func:`corofsi.aero.auto_wake_rows`,
    resolved when the case is read; a sweep resolves it per speed)."""
    free_wake_rows: int = key(0, ge=0, le=MAX_COUNT)
    """Rows of the wake convected with the local velocity (roll-up); the rest follow the free stream."""
    mirror_root: bool = False
    """Add the image across y = 0 (a wind-tunnel wall at the plate's root)."""
    surface: str = key("auto", choices=SURFACES, auto=True)
    """Where the plate's motion enters the flow: ``"deformed"`` (the lattice follows the plate, paper
    eq. 16) | ``"transpiration"`` (the flat lattice, the motion as normal wash: the consistent
    linearisation, one back-substitution per step) | ``"auto"`` (transpiration for a linear structure,
    deformed for a corotational one). Extension of CASES.md."""
    wake_velocity: str = key("auto", choices=WAKE_VELOCITIES, auto=True)
    """Where the loads take the wake-induced velocity: ``"collocation"`` (each panel's collocation point,
    as Katz & Plotkin §13.12 do; a third of the wake work) | ``"midpoints"`` (every bound segment's
    midpoint) | ``"auto"`` (collocation for ``aeroelastic`` and ``sweep``, midpoints for ``aero``). The
    bound rings' own velocity is always taken at the midpoints. Extension of CASES.md."""
    far_wake_chords: float | None = key(None, gt=0, le=MAX_LENGTH)
    """Far wake (off unless given): wake rows more than this many reference chords behind the trailing
    edge act on the surface as coarse rings of 4 rows with their mean circulation (benches/README.md:
    the error against the exact sum and the speed-up). Extension of CASES.md."""
    shed_vorticity_force: bool | None = key(None)
    """Whether the loads put a Kutta-Joukowski force on the vorticity shed in the last step (the net
    strength of the trailing bound segment and the newest wake ring's leading one). That sheet is
    force-free in the limit dt -> 0, and Katz & Plotkin's panel loads (§13.12) count only each ring's
    leading segment; the force on it is an O(dt) error, the time march's largest on a light plate
    (docs/flutter.md, "The time march's default dt"). None: false for a plate in the flow
    (``aeroelastic``, ``sweep``, ``static_aeroelastic``, ``flutter``), true for a rigid ``aero`` wing
    (its validated unsteady loads; resolved when the case is read). Extension of CASES.md."""

    @property
    def wake_velocity_at_collocation(self) -> bool:
        """True when the loads take the wake velocity at the collocation points (``"auto"`` resolved)."""
        if self.wake_velocity == "auto":
            raise CaseError('flow.wake_velocity = "auto": not resolved')
        return self.wake_velocity == "collocation"

    @property
    def shed_force(self) -> bool:
        """``shed_vorticity_force`` with its default resolved (:mod:`corofsi.case.resolve`)."""
        if self.shed_vorticity_force is None:
            raise CaseError("flow.shed_vorticity_force: not resolved")
        return self.shed_vorticity_force


@dataclass(frozen=True, kw_only=True)
class Wing:
    """``[wing]``: a rigid wing for ``type = "aero"``; leading edge on x = 0, y from -span/2 to +span/2."""

    chord: float = key(gt=0, ge=MIN_LENGTH, le=MAX_LENGTH)
    """Root chord, m."""
    span: float = key(gt=0, ge=MIN_LENGTH, le=MAX_LENGTH)
    """m."""
    planform: str = key("rectangle", choices=PLANFORMS)
    """``"rectangle"`` | ``"elliptic"`` | ``"tapered"``."""
    taper_ratio: float = key(1.0, gt=0, le=100.0)
    """Tip chord / root chord (tapered)."""
    sweep_deg: float = key(0.0, gt=-80, lt=80)
    """Leading-edge sweep, degrees (tapered)."""

    @property
    def aspect_ratio(self) -> float:
        if self.planform == "elliptic":
            area = math.pi * self.chord * self.span / 4
        else:
            area = 0.5 * (1 + self.taper_ratio) * self.chord * self.span
        return self.span**2 / area


@dataclass(frozen=True, kw_only=True)
class Output:
    """``[output]``: which result files to write."""

    plots: bool = True
    """PNG figures."""
    vtu: bool = True
    """VTU/PVD files for ParaView."""
    snapshot_every: int = key(0, ge=0, le=MAX_COUNT)
    """Steps between VTU snapshots of time-marching runs (0: about 100 per run)."""
    history_every: int = key(0, ge=0, le=MAX_COUNT)
    """Steps between flushes of history.h5 (a killed run loses at most this many); 0: about once a
    second."""


@dataclass(frozen=True, kw_only=True)
class Resources:
    """``[resources]``: the limits a case is checked against before any work (:mod:`corofsi.case.resources`).
    Extension of CASES.md."""

    allow_large: bool = False
    """Run a case even when its estimated memory or time exceeds the limits."""
    memory_gb: float = key(0.0, ge=0, le=1e9)
    """GiB a run may take (0: half this machine's physical memory)."""
    max_hours: float = key(48.0, gt=0, le=1e9)
    """Estimated hours a run may take."""


# ============================================================================================= the case


@dataclass(frozen=True, kw_only=True)
class Case:
    """A validated case. Build it with :func:`load_case`."""

    name: str
    analysis: Analysis
    structure: Structure | None = None
    wing: Wing | None = None
    loads: Loads = field(default_factory=Loads)
    monitors: tuple[Monitor, ...] = ()
    flow: Flow | None = None
    output: Output = field(default_factory=Output)
    resources: Resources = field(default_factory=Resources)
    source: Path | None = field(default=None, compare=False)
    """The case file (None for a dict)."""
    base_dir: Path = field(default_factory=Path.cwd, compare=False)
    """Relative paths resolve against this directory (the case file's)."""

    # -- accessors for the runners
    def analysis_as(self, cls: type[A]) -> A:
        """``analysis`` as the runner's type ``cls`` (a typed view; a CaseError for another type)."""
        if not isinstance(self.analysis, cls):
            raise CaseError(f"analysis.type = {_show(self.analysis.type)}: not a {cls.__name__}")
        return self.analysis

    @property
    def plate(self) -> Structure:
        """``structure`` (a CaseError when the case has a rigid ``[wing]`` instead)."""
        return self._structure()

    @property
    def stream(self) -> Flow:
        """``flow`` (a CaseError when the case has none)."""
        if self.flow is None:
            raise CaseError(f"flow: missing (analysis.type = {_show(self.analysis.type)})")
        return self.flow

    def build_model(self) -> ShellModel:
        """The ShellModel with its supports (see :meth:`Structure.build_model`)."""
        return self._structure().build_model()

    def fixed_mask(self) -> NDArray[np.bool_]:
        return self._structure().fixed_mask()

    def load_set(self, model: ShellModel) -> LoadSet:
        """The loads as nodal arrays on ``model`` (built once; evaluate at any time)."""
        return LoadSet(self, model)

    def monitor_interpolation(self) -> MonitorInterpolation:
        return MonitorInterpolation(self.monitors, self._structure().n_nodes)

    def dynamics_scheme(self) -> Scheme:
        """The ``Dynamics`` scheme for this case's integrator and structural model: a linear structure
        always integrates with ``"linear-newmark"``."""
        a = self.analysis
        if not isinstance(a, DynamicAnalysis | AeroelasticAnalysis):
            raise CaseError(f"analysis.type = {_show(a.type)}: has no time integrator")
        if self._structure().model == "linear":
            return "linear-newmark"
        return cast(Scheme, a.integrator)

    @property
    def chord(self) -> float:
        """Reference chord, m: the wing's chord, or the plate's root chord (its planform's chord at the
        root; a rectangle's x extent). ``dt = "auto"`` is this over panels_x over the speed."""
        if self.wing is not None:
            return self.wing.chord
        mesh = self._structure().mesh
        try:
            return mesh.planform().root_chord
        except CorofsiError:  # no planform (e.g. a plate with a hole): the x extent
            return float(np.ptp(mesh.nodes[:, 0]))

    def time_step(self) -> float:
        """The analysis time step, s (``"auto"`` was resolved when the case was read,
        :mod:`corofsi.case.resolve`)."""
        a = self.analysis
        dt = a.dt if isinstance(a, DynamicAnalysis | AeroelasticAnalysis | AeroAnalysis) else None
        if not isinstance(dt, float):
            raise CaseError(f"analysis.dt = {_show(dt)}: not resolved (type = {_show(self.analysis.type)})")
        return dt

    def wake_rows(self) -> int:
        """Wake rows kept (``"auto"`` was resolved when the case was read)."""
        if self.flow is None or not isinstance(self.flow.wake_rows, int):
            raise CaseError("flow.wake_rows: not resolved (needs [flow] and its speed)")
        return self.flow.wake_rows

    def _structure(self) -> Structure:
        if self.structure is None:
            raise CaseError(f"structure: missing (analysis.type = {_show(self.analysis.type)} has a [wing])")
        return self.structure

    def to_dict(self) -> dict[str, Any]:
        """The validated case with every default filled in, as plain data under the case file's keys
        (``load_case(case.to_dict())`` gives an equal case; written to ``case.json``)."""
        plain = _plain(self)
        plain.pop("source", None)
        plain.pop("base_dir", None)
        if self.structure is None:  # a rigid [wing]: no structural tables
            plain.pop("loads", None)
            plain.pop("monitors", None)
        if "monitors" in plain:
            plain["monitor"] = plain.pop("monitors")
        return plain


def _plain(obj: Any) -> Any:
    if hasattr(obj, "__dataclass_fields__"):
        out: dict[str, Any] = {}
        for f in fields(obj):
            if f.metadata.get("internal"):
                continue
            v = getattr(obj, f.name)
            if v is None:
                if f.name == "initial":  # no initial perturbation: an empty table (absent means the default)
                    out["initial"] = {}
                continue
            out["mesh" if f.name == "mesh_file" else f.name] = _plain(v)
        return out
    if isinstance(obj, tuple | list):
        return [_plain(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj
