"""Geometrically nonlinear structure: corotational statics and time integration.

    from corofsi.structure import Section, ShellModel
    from corofsi.nonlinear import Dynamics, solve_nonlinear_static

    model = ShellModel.rectangle(12.0, 1.0, 16, 1, Section(thickness=0.1, E=1.2e6, nu=0.0, rho=1.0))
    model.fixed[model.nodes_on_edge("xmin")] = True
    loads = np.zeros((model.n_nodes, 6))
    loads[model.nodes_on_edge("xmax"), 4] = -50 * np.pi / 6      # end moment, rolls the strip up
    result = solve_nonlinear_static(model, loads, steps=20)

The element is the linear flat shell of ``corofsi.structure`` made geometrically nonlinear by Crisfield's
corotational formulation (paper §2.1, eqs. 1-3): an element frame from the diagonals and a 2-D polar
decomposition, deformational local DOFs, ``f = T^T f_L`` and the consistent tangent
``K_T = T^T K_L T + K_tsigma``. Nodal rotations are finite and updated multiplicatively; displacement
arrays carry them as rotation vectors (|theta| <= pi; a triad past pi is shown by its equivalent vector).

Time integration (``Dynamics``): the approximately-energy-conserving algorithm of paper eqs. 4-14,
nonlinear implicit Newmark (trapezoidal rule) and linear Newmark, with Rayleigh damping
``C = a M + b K0`` and kinetic, strain, external-work and damping-work energies every step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from corofsi import _core
from corofsi._convert import integer, number
from corofsi.errors import InputError

if TYPE_CHECKING:
    from corofsi.structure import ShellModel

__all__ = [
    "Dynamics",
    "FixedPointForce",
    "NonlinearStaticResult",
    "Scheme",
    "StepInfo",
    "corotational_model",
    "solve_nonlinear_static",
    "tangent_stiffness",
]

Scheme = Literal["energy-conserving", "newmark", "linear-newmark"]


@dataclass(frozen=True)
class FixedPointForce:
    """The paper's eq. 17 force: magnitude ``magnitude`` (N) on ``node``, always directed from the
    node's current position towards the fixed point ``target`` (m)."""

    node: int
    magnitude: float
    target: tuple[float, float, float]

    def _spec(self) -> tuple[int, float, tuple[float, float, float]]:
        t = tuple(float(v) for v in self.target)
        if len(t) != 3:
            raise InputError(f"FixedPointForce.target = {self.target!r}: must have 3 coordinates")
        return (int(self.node), float(self.magnitude), (t[0], t[1], t[2]))


@dataclass(frozen=True)
class NonlinearStaticResult:
    """Converged equilibrium points of a nonlinear static analysis.

    Attributes:
        displacements: one (n_nodes, 6) array per load step (translations, rotation vectors).
        load_factors: (n_steps,) load factor of each step (k/steps for Newton; the arc-length path).
        iterations: (n_steps,) Newton iterations spent on each step.
    """

    displacements: list[NDArray[np.float64]]
    load_factors: NDArray[np.float64]
    iterations: NDArray[np.int64]


@dataclass(frozen=True)
class StepInfo:
    """What one time step took: corrector iterations and the final residual norm (N)."""

    iterations: int
    residual: float


def _shell_model(model: object) -> ShellModel:
    from corofsi.structure import ShellModel

    if not isinstance(model, ShellModel):
        raise InputError(f"model = {model!r}: must be a corofsi.structure.ShellModel")
    return model


def corotational_model(model: object) -> _core.CorotationalModelCore:
    """The Rust corotational handle of a ``corofsi.structure.ShellModel`` (same mesh, section,
    supports and drilling factor): the one corotational model its Rust shell model holds."""
    return _shell_model(model).corotational_core


def tangent_stiffness(model: object, displacement: ArrayLike) -> NDArray[np.float64]:
    """The consistent tangent K_T = T^T K_L T + K_t_sigma (paper eq. 3, material plus geometric part;
    the matrix the Newton solver factorises) of ``model`` (a ``ShellModel``) in the state
    ``displacement`` (n, 6) (translations, rotation vectors), dense (6n, 6n), supports not applied, with
    respect to translation and spin increments. In the undeformed state it is the linear stiffness."""
    core = corotational_model(model)
    n = core.n_nodes
    d = _dof_array("displacement", displacement, n)
    rows, cols, vals = core.tangent_stiffness(d)
    k = np.zeros((6 * n, 6 * n))
    np.add.at(k, (rows, cols), vals)
    return k


def _dof_array(name: str, a: ArrayLike | None, n_nodes: int) -> NDArray[np.float64]:
    """A nodal (n_nodes, 6) array for the core (zeros for None); a non-finite entry is the core's check
    (an InputError naming ``displacement``, ``velocity`` or ``loads``)."""
    if a is None:
        return np.zeros((n_nodes, 6))
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.shape != (n_nodes, 6):
        raise InputError(f"{name}: expected shape ({n_nodes}, 6), received {arr.shape}", key=name)
    return arr


def _fixed_points(forces: Sequence[FixedPointForce]) -> list[tuple[int, float, tuple[float, float, float]]]:
    out = []
    for f in forces:
        if not isinstance(f, FixedPointForce):
            raise InputError(f"fixed_point_forces: {f!r} is not a FixedPointForce")
        out.append(f._spec())
    return out


def solve_nonlinear_static(
    model: object,
    loads: ArrayLike | None,
    *,
    pressure: float = 0.0,
    follower: bool = False,
    steps: int = 10,
    tol: float = 1e-8,
    max_iterations: int = 30,
    arc_length: bool = False,
    fixed_point_forces: Sequence[FixedPointForce] = (),
    lambda_max: float = 1.0,
) -> NonlinearStaticResult:
    """Geometrically nonlinear statics of ``model`` under the reference load scaled by a load factor.

    Newton-Raphson with the consistent corotational tangent (paper eq. 3) in ``steps`` equal load steps
    (a failing step is retried with a line search, then bisected), or, with ``arc_length=True``,
    Crisfield's cylindrical arc length (at most ``steps`` steps, until the load factor reaches
    ``lambda_max``) for limit points and snap-through.

    Args:
        model: a ``corofsi.structure.ShellModel``.
        loads: (n_nodes, 6) nodal forces (N) and moments (N m) in global axes, or None.
        pressure: uniform pressure (Pa) along each element's +normal.
        follower: the pressure follows the current normal and area (with its load stiffness);
            otherwise it is dead (initial geometry).
        steps: load steps (Newton) or the maximum number of arc-length steps.
        tol: relative residual tolerance.
        max_iterations: Newton iterations per step.
        arc_length: use the cylindrical arc-length method.
        fixed_point_forces: forces directed at fixed points (paper eq. 17).
        lambda_max: arc length stops once the load factor reaches it.

    Raises:
        ConvergenceError: a load step did not converge (the message gives step, iteration, residual).
        InputError: a wrong shape or value.
    """
    # steps >= 1, max_iterations >= 1 and a finite tol > 0 are the core's checks (StaticOptions; keys
    # "steps", "max_iterations", "tolerance"); here only the conversion to numbers
    steps_i, max_it = integer("steps", steps), integer("max_iterations", max_iterations)
    tol_f = number("tol", tol)
    shell = _shell_model(model)
    f = _dof_array("loads", loads, shell.n_nodes)
    # the Rust shell model keeps its corotational model and tangent system between these solves
    disp, lf, it = shell.core.solve_nonlinear_static(
        f,
        pressure=float(pressure),
        follower=bool(follower),
        steps=steps_i,
        tol=tol_f,
        max_iterations=max_it,
        arc_length=bool(arc_length),
        fixed_point_forces=_fixed_points(fixed_point_forces),
        lambda_max=float(lambda_max),
    )
    return NonlinearStaticResult(displacements=[d for d in disp], load_factors=lf, iterations=it)


class Dynamics:
    """Structural time integration of ``model``, advanced one step at a time.

    Schemes:
        "energy-conserving": Crisfield's approximately-energy-conserving corotational algorithm exactly as
            paper eqs. 4-14; ``step`` takes the mid-step load f_e,m+ (eq. 5).
        "newmark": nonlinear implicit Newmark, trapezoidal rule (beta = 1/4, gamma = 1/2), corotational
            force and tangent; ``step`` takes the load at t + dt.
        "linear-newmark": the trapezoidal rule on the linear model (one factorisation).

    In the ISS coupling the fluid's F_{t+dt/2} is passed to ``step`` for every scheme.

    Args:
        model: a ``corofsi.structure.ShellModel``.
        scheme: see above.
        dt: time step (s).
        rayleigh: (a, b) of the Rayleigh damping C = a M + b K0 (K0 the initial linear stiffness).
        lumped_mass: HRZ-lumped instead of consistent mass.
        tol: relative residual tolerance of the corrector.
        max_iterations: corrector iterations per step.
        modified_newton: energy-conserving scheme only: keep the factorised corrector tangent of an
            earlier step, its iterations Anderson-accelerated (at most 6, while the last one's
            contraction predicts convergence within 5 more, about a factorisation's cost), then
            refactorise once and keep that while each iteration cuts the residual tenfold. Same
            converged steps (same tolerance), fewer factorisations; off: full Newton, eq. 13
            refactorised every iteration.
        max_step_halvings: nonlinear schemes: a step whose corrector fails is retried as two steps of dt/2
            under the same load, recursively down to dt / 2**max_step_halvings (0: no retries, the scheme's
            own behaviour, as the paper's energy-conserving vs Newmark comparisons need).

    The integration starts at rest, undeformed, at t = 0; ``set_state`` sets other initial conditions
    (a released static solution, a mode shape, an initial velocity).
    """

    def __init__(
        self,
        model: object,
        scheme: Scheme = "energy-conserving",
        dt: float = 1e-3,
        rayleigh: tuple[float, float] = (0.0, 0.0),
        lumped_mass: bool = False,
        tol: float = 1e-8,
        max_iterations: int = 30,
        modified_newton: bool = False,
        max_step_halvings: int = 0,
    ) -> None:
        # the scheme's name, dt > 0, the Rayleigh coefficients >= 0 (finite), tol > 0 and the counts are
        # the core's checks (Scheme::from_name, DynamicsOptions), InputErrors naming the key
        if not isinstance(scheme, str):
            raise InputError(f"scheme = {scheme!r}: must be a string", key="scheme", value=scheme)
        a, b = (float(v) for v in rayleigh)
        self._model = model
        self._core_model = corotational_model(model)
        self._n = self._core_model.n_nodes
        self.scheme: Scheme = scheme
        self.dt = number("dt", dt)
        self._core = _core.DynamicsCore(
            self._core_model,
            scheme,
            self.dt,
            (a, b),
            bool(lumped_mass),
            number("tol", tol),
            integer("max_iterations", max_iterations),
            bool(modified_newton),
            integer("max_step_halvings", max_step_halvings),
        )

    @property
    def model_core(self) -> _core.CorotationalModelCore:
        """The Rust corotational model (internal force, gravity loads)."""
        return self._core_model

    uses_initial_loads = False
    """``set_state`` takes no initial loads: each scheme's first step starts from the state alone."""

    def set_state(
        self, displacement: ArrayLike, velocity: ArrayLike | None = None, loads: ArrayLike | None = None
    ) -> None:
        """Initial conditions: displacement (n_nodes, 6) (translations, rotation vectors) and velocity
        (n_nodes, 6) (translational and angular; zero when None). Time restarts at 0. ``loads`` must be
        None (``uses_initial_loads`` is false: the schemes need no initial acceleration)."""
        if loads is not None:
            raise InputError("Dynamics.set_state: loads = ...: this integrator takes no initial loads")
        d = _dof_array("displacement", displacement, self._n)
        v = _dof_array("velocity", velocity, self._n)
        self._core.set_state(d, v)

    def step(
        self,
        loads: ArrayLike | None = None,
        pressure: float = 0.0,
        follower: bool = False,
        fixed_point_forces: Sequence[FixedPointForce] = (),
    ) -> StepInfo:
        """Advance one step under nodal loads (n_nodes, 6), a uniform pressure (Pa, dead or follower) and
        eq. 17 forces: the mid-step load for "energy-conserving", the load at t + dt for Newmark.

        Raises:
            ConvergenceError: the corrector did not converge.
            DivergenceError: the response became non-finite or exceeded the divergence limit.
        """
        f = None if loads is None else _dof_array("loads", loads, self._n)
        it, res = self._core.step(f, float(pressure), bool(follower), _fixed_points(fixed_point_forces))
        return StepInfo(iterations=int(it), residual=float(res))

    @property
    def time(self) -> float:
        """Current time (s)."""
        return float(self._core.time)

    @property
    def steps(self) -> int:
        """Steps taken since the last ``set_state``."""
        return int(self._core.steps)

    @property
    def step_halvings(self) -> int:
        """Failed steps retried as two half steps (``max_step_halvings``)."""
        return int(self._core.step_halvings)

    @property
    def factorisations(self) -> int:
        """Tangent factorisations so far (fewer than iterations with ``modified_newton``)."""
        return int(self._core.factorisations)

    @property
    def displacement(self) -> NDArray[np.float64]:
        """(n_nodes, 6): translations (m) and rotation vectors (rad)."""
        return self._core.displacement()

    @property
    def velocity(self) -> NDArray[np.float64]:
        """(n_nodes, 6): translational (m/s) and angular (rad/s) velocities."""
        return self._core.velocity()

    @property
    def positions(self) -> NDArray[np.float64]:
        """(n_nodes, 3): current node positions (m)."""
        return self._core.positions()

    def energies(self) -> dict[str, float]:
        """Kinetic and strain energy now, external work and damping work since the start (J)."""
        k, u, w, dw = self._core.energies()
        return {"kinetic": k, "strain": u, "external_work": w, "damping_work": dw}

    def __repr__(self) -> str:
        return f"Dynamics({self.scheme!r}, dt = {self.dt:g} s, t = {self.time:g} s)"
