"""The paper's aeroelastic plate (Relvas & Suleman §5.2) end to end: ISS coupling, spline, post-processing.

Reference numbers (tests/data/README.md, "Aeroelastic plate"): f1..f4 = 2.99, 7.28, 19.05, 24.27 Hz;
decay at 10 m/s; linear flutter (modes 1 and 2 coalescing) at 42 m/s; at 44 m/s the linear structure
diverges and the corotational one settles into an LCO after about 1 s. The plate's side and thickness
were fixed from f1 and V_f (docs/paper_case.md); f2..f4 and everything else are predictions.

The default run holds the fast, honest subset (structural frequencies, spline/ISS consistency on the
paper's grids, a linear run at 10 m/s that decays, the divergence guard, resume); the studies that
take minutes (the sweep through flutter, the 44 m/s linear/nonlinear pair, initial-mode independence,
the wake length) are marked slow.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from corofsi.analysis import aeroelastic, run_case
from corofsi.analysis.aeroelastic import (
    PAPER_FLUTTER_SPEED,
    PAPER_FREQUENCIES_HZ,
    PAPER_SIDE,
    PAPER_THICKNESS,
    build,
    paper_case,
    simulate,
    summarise,
)
from corofsi.case import load_case
from corofsi.output import read_history
from corofsi.post.damping import ResponseTrend

A = PAPER_SIDE


def _case(speed, **kw):
    return load_case(paper_case(speed, **kw))


# ------------------------------------------------------------------------------------------ fast


def test_paper_plate_frequencies():
    """f1 = 2.99 Hz on the converged mesh by construction (the case's 8 x 8 mesh within 0.5 %); f2..f4 are
    predictions, within 3 % of the paper's."""
    from corofsi.structure import Section, ShellModel
    from corofsi.studies.paper import paper_thickness

    sec = Section(thickness=PAPER_THICKNESS, E=70e9, nu=0.3, rho=2700.0)
    probe = ShellModel.rectangle(A, A, 8, 8, sec)
    fixed = np.zeros((probe.n_nodes, 6), dtype=bool)
    fixed[probe.nodes_on_edge("ymin")] = True
    f, _ = ShellModel.rectangle(A, A, 8, 8, sec, fixed=fixed).modes(4)
    assert f[0] == pytest.approx(PAPER_FREQUENCIES_HZ[0], rel=0.005)  # measured 2.998 Hz
    for got, ref in zip(f[1:], PAPER_FREQUENCIES_HZ[1:], strict=True):
        assert abs(got - ref) / ref < 0.03
    assert PAPER_THICKNESS / A**2 == pytest.approx(3.49e-3, rel=0.01)  # Leissa's thin-plate value
    # h / a^2 is the 1/n^2 extrapolation of the mesh sequence (docs/paper_case.md): 32 x 32 is within 0.05 %
    assert paper_thickness(1.0, n=32) == pytest.approx(PAPER_THICKNESS / A**2, rel=5e-4)


def test_spline_and_iss_are_consistent_on_the_paper_grids():
    """Rigid motions reach the lattice exactly; loads do the same work; eqs. 15-16 hold in the run."""
    r = build(_case(10.0, model="linear", t_end=0.05))
    c = r.coupling
    nodes = r.case.structure.mesh.nodes
    th = 0.3
    rot = np.array([[1, 0, 0], [0, math.cos(th), -math.sin(th)], [0, math.sin(th), math.cos(th)]])
    disp = nodes @ (rot - np.eye(3)).T + np.array([0.01, -0.02, 0.03])
    exact = r.corners @ (rot - np.eye(3)).T + np.array([0.01, -0.02, 0.03])
    assert np.max(np.abs(c.surface(disp) - (r.corners + exact))) < 1e-12
    rng = np.random.default_rng(0)
    f_aero = rng.normal(size=(13, 30, 3))
    u = rng.normal(size=(nodes.shape[0], 3))
    loads = c.structural_loads(f_aero)
    assert np.sum(c.load_spline.to_targets(u) * f_aero) == pytest.approx(np.sum(u * loads[:, :3]), rel=1e-12)
    c.initialize(r.initial_displacement, r.initial_velocity)
    assert np.allclose(c.x_half, r.initial_displacement[:, :3], atol=1e-15)  # eq. 15 with zero velocity
    for _ in range(5):
        v_n = np.asarray(r.dynamics.velocity)[:, :3].copy()
        x_prev = c.x_half.copy()
        p_n = np.asarray(r.dynamics.displacement)[:, :3].copy()
        c.advance()
        assert np.allclose(c.x_half, x_prev + r.dt * v_n, atol=1e-14)  # eq. 16
        assert np.allclose(c.x_half, p_n + 0.5 * r.dt * v_n, atol=1e-10)  # trapezoidal structure


def test_linear_run_at_10ms_decays(tmp_path):
    """Fig. 12: started in mode 2 at 10 m/s the plate vibrates near f2 and decays (paper §5.2)."""
    case = paper_case(10.0, model="linear", t_end=1.5, initial_mode=2, amplitude=0.01)
    case["output"] = {"plots": True, "vtu": False}
    s = run_case(case, out=tmp_path, progress=False)
    assert s["status"] == "ok"
    assert s["response"] == "damped"
    assert "message" not in s  # 1.5 s holds many cycles: the verdict is a finding, with no caveat
    z2, f2 = s["modal_damping"][1], s["modal_frequency_hz"][1]
    assert z2 > 0.0
    assert 0.7 * PAPER_FREQUENCIES_HZ[1] < f2 < 1.05 * PAPER_FREQUENCIES_HZ[1]  # lowered by added mass
    tip = s["monitors"][2]
    assert tip["lco_amplitude"] < 0.7 * tip["max_abs_w"]  # the last quarter is below the start
    assert s["energy_balance_error"] < 1e-6
    for png in ("tip_history.png", "mode_decomposition.png", "uvw.png", "phase_portrait.png", "energy.png"):
        assert (tmp_path / png).stat().st_size > 1000
    h = read_history(tmp_path / "history.h5")
    assert h["time"].size == s["steps"] + 1
    assert np.all(np.isfinite(h["monitors/displacement"]))


@pytest.mark.parametrize("t_end, says", [(1e-4, "samples: too short"), (0.05, "cycle(s) in the last half")])
def test_a_run_too_short_to_classify_says_so(tmp_path, t_end, says):
    """A run shorter than a cycle or two still finishes `ok`, but its summary's message says that the
    `response` is not a finding and how long a run decides it (four periods of mode 1)."""
    case = paper_case(44.0, t_end=t_end)
    case["output"] = {"plots": False, "vtu": False}
    s = run_case(case, out=tmp_path, progress=False)
    assert s["status"] == "ok" and s["response"] in ("damped", "lco")
    assert says in s["message"]
    f1 = s["structural_frequencies_hz"][0]
    assert f"at least {4.0 / f1:.3g} s" in s["message"]


def test_modified_newton_marches_as_full_newton_with_a_tangent_kept_over_steps(tmp_path):
    """The paper case's corrector, modified Newton (its default: a stale tangent, Anderson-accelerated)
    against full Newton (eq. 13 refactorised every iteration): the same steps to the corrector's tolerance
    (1e-8 relative), with a factorisation on fewer than one step in two. Without the acceleration the
    stale tangent stalls after its first correction and modified Newton refactorised on every step
    (measured over these 110 steps: 111 factorisations; with it 40, and 119 in the demo's first 584)."""
    runs = {}
    for tangent in ("modified", "full"):
        case = paper_case(44.0, t_end=0.15)
        case["analysis"]["tangent"] = tangent
        case["output"] = {"plots": False, "vtu": False}
        r = build(load_case(case))
        simulate(r, tmp_path / tangent, progress=False)
        h = read_history(tmp_path / tangent / "history.h5")
        runs[tangent] = (h["monitors/displacement"][:, :, 2], r.dynamics.factorisations, r.n_steps)
    (w_mod, f_mod, steps), (w_full, f_full, _) = runs["modified"], runs["full"]
    scale = np.max(np.abs(w_full))
    assert np.max(np.abs(w_mod - w_full)) < 1e-6 * scale  # measured 6.2e-9
    assert f_mod < steps / 2, f"{f_mod} factorisations in {steps} steps"  # measured 40 in 110
    assert f_full > 2 * steps  # measured 284: every iteration


def test_divergent_run_stops_before_nan_and_keeps_its_history(tmp_path):
    case = paper_case(60.0, model="linear", t_end=3.0)
    case["analysis"]["divergence_limit"] = 0.05
    case["output"] = {"plots": False, "vtu": False}
    s = run_case(case, out=tmp_path, progress=False)
    assert s["status"] == "diverged" and s["response"] == "divergent"
    assert "divergence limit" in s["message"]
    assert s["steps"] < s["steps_planned"]
    h = read_history(tmp_path / "history.h5")
    assert np.all(np.isfinite(h["monitors/displacement"]))
    assert np.max(np.abs(h["monitors/displacement"][:, :, 2])) <= 0.05


def test_resume_continues_a_killed_run(tmp_path):
    """A run interrupted at step 40 and resumed ends where an uninterrupted run ends."""
    case = _case(30.0, model="linear", t_end=0.3)
    ref = summarise(*_run_to_end(case, None))

    class Killed(Exception):
        pass

    def kill(step):
        if step == 40:
            raise Killed

    r = build(case)
    with pytest.raises(Killed):
        simulate(r, tmp_path, on_step=kill)
    r2 = build(case)
    status, msg, hist = simulate(r2, tmp_path, resume=True)
    s = summarise(r2, hist, status, msg)
    assert s["steps"] == ref["steps"]
    got = np.array([m["max_w"] for m in s["monitors"]])
    want = np.array([m["max_w"] for m in ref["monitors"]])
    assert np.allclose(got, want, rtol=1e-9, atol=1e-12)


def _run_to_end(case, out):
    r = build(case)
    status, msg, hist = simulate(r, out)
    return r, hist, status, msg


def test_gravity_is_a_dead_load_with_its_work_in_the_balance(tmp_path):
    """[loads] gravity in an aeroelastic run: the static preload is the nonlinear static sag (the 10 m/s
    flow adds 0.1 %; beam theory, 1.545 g / omega_1^2 = 42.9 mm, within 3 %), the plate then oscillates
    about it, and kinetic + strain + dissipated - aerodynamic - gravity work stays constant."""
    from corofsi.analysis.aeroelastic import static_preload

    case = paper_case(10.0, t_end=0.3, gravity=(0.0, 0.0, -9.81))
    case["output"] = {"plots": False, "vtu": False}
    r = build(load_case(case))
    sag = static_preload(r)[:, 2]
    statics = {k: v for k, v in case.items() if k in ("name", "structure", "loads")}
    statics["structure"] = {k: v for k, v in statics["structure"].items() if k != "rayleigh"}
    statics["analysis"] = {"type": "static", "load_steps": 2}
    ref = run_case(statics, out=None, progress=False)["max_abs_w"]
    assert np.max(np.abs(sag)) == pytest.approx(ref, rel=3e-3)
    omega1 = 2 * math.pi * PAPER_FREQUENCIES_HZ[0]
    assert np.max(np.abs(sag)) == pytest.approx(1.545 * 9.81 / omega1**2, rel=0.03)
    r, hist, status, msg = _run_to_end(load_case(case), tmp_path)
    s = summarise(r, hist, status, msg)
    assert status == "ok" and s["energy_balance_error"] < 1e-6
    tip = s["monitors"][2]
    assert tip["mean_w_last_quarter"] == pytest.approx(-ref, rel=0.01)
    h = read_history(tmp_path / "history.h5")
    assert np.any(h["energy/dead_work"] != 0.0)


def test_paper_case_is_the_demo():
    c = paper_case()
    assert c["flow"]["speed"] == 44.0 and c["structure"]["model"] == "corotational"
    assert c["flow"]["panels_x"] == 13 and c["flow"]["panels_y"] == 30
    case = load_case(c)
    assert case.time_step() == pytest.approx(A / 13 / 44.0)


# ------------------------------------------------------------------------------------------ slow


def _discrete_flutter(**kw):
    """The linear flutter analysis of the march's own model (discrete method: the same lattice, wake,
    loads and dt = dx / V; ``corofsi.studies.paper.paper_flutter_case``)."""
    import tempfile

    from corofsi.studies.paper import paper_flutter_case

    c = paper_flutter_case(method="discrete", **kw)
    c["output"] = {"plots": False}
    with tempfile.TemporaryDirectory() as tmp:
        return run_case(c, out=tmp, progress=False)


@pytest.mark.slow
def test_linear_flutter_at_42ms_with_modes_1_and_2_coalescing(tmp_path):
    """Sweep of the linear plate: the damping of the flutter pole crosses zero where the linear flutter
    analysis of the same discretisation puts it (40.96 m/s; 42.0 m/s converged, the paper's value used to
    fix a): the time-marched full FE structure checks the modal eigen-analysis within 1 %."""
    from corofsi.analysis.sweep import paper_sweep_case

    linear = _discrete_flutter()
    case = paper_sweep_case([38.0, 40.0, 42.0, 44.0, 46.0], workers=2)
    case["output"] = {"plots": True, "vtu": False}
    s = run_case(case, out=tmp_path, progress=False)
    print(f"sweep: flutter {s['flutter_speed']:.3f} m/s, analysis {linear['flutter_speed']:.3f} m/s")
    assert s["flutter_speed"] == pytest.approx(linear["flutter_speed"], rel=0.01)
    assert s["flutter_speed"] == pytest.approx(PAPER_FLUTTER_SPEED, rel=0.04)  # the 13 x 30 lattice's -2.5 %
    i44 = s["speeds"].index(44.0)
    f1, f2 = s["modal_frequency_hz"][i44][:2]
    assert f1 == pytest.approx(f2, rel=0.02)  # q1 and q2 carry the same (flutter) pole
    assert s["flutter_frequency_hz"] == pytest.approx(linear["flutter_frequency_hz"], rel=0.02)
    assert (tmp_path / "vg.png").exists()


LCO_TIP = 6.0e-3  # m, half peak-to-peak of the tip's w on the limit cycle at 44 m/s (docs/paper_case.md)
LCO_FREQUENCY = 5.06  # Hz, the same cycle


@pytest.mark.slow
def test_44ms_linear_diverges_corotational_settles_into_an_lco(tmp_path):
    """Fig. 16: above flutter the linear plate grows, the corotational one settles into an LCO."""
    lin = paper_case(44.0, model="linear", t_end=2.0)
    lin["output"] = {"plots": False, "vtu": False}
    s_lin = run_case(lin, out=tmp_path / "linear", progress=False)
    assert s_lin["response"] == "divergent"
    assert s_lin["modal_damping"][1] < 0
    nl = paper_case(44.0, model="corotational", t_end=5.0)
    nl["output"] = {"plots": False, "vtu": False}
    s_nl = run_case(nl, out=tmp_path / "nonlinear", progress=False)
    assert s_nl["status"] == "ok"
    assert s_nl["response"] == "lco"
    print(f"44 m/s: LCO tip amplitude {s_nl['lco_amplitude'][2]:.5f} m at {s_nl['lco_frequency_hz']:.3f} Hz")
    assert s_nl["lco_amplitude"][2] == pytest.approx(LCO_TIP, rel=0.1)
    assert s_nl["lco_frequency_hz"] == pytest.approx(LCO_FREQUENCY, rel=0.02)
    # the linear run has grown past the limit cycle by the end
    assert s_lin["monitors"][2]["lco_amplitude"] > s_nl["lco_amplitude"][2]


@pytest.mark.slow
def test_the_lco_does_not_depend_on_the_initial_mode(tmp_path):
    """Fig. 17: started from mode 1 (from below) or mode 2 (from above), the same limit cycle."""
    amps = []
    for mode, amplitude in ((1, 0.02), (2, 0.01)):
        c = paper_case(44.0, model="corotational", t_end=5.0, initial_mode=mode, amplitude=amplitude)
        c["output"] = {"plots": False, "vtu": False}
        s = run_case(c, out=tmp_path / f"mode{mode}", progress=False)
        assert s["response"] == "lco"
        amps.append(s["lco_amplitude"][2])
    print(f"LCO tip amplitude from mode 1 / mode 2: {amps[0]:.5f} / {amps[1]:.5f} m")
    assert amps[0] == pytest.approx(amps[1], rel=0.05)


@pytest.mark.slow
def test_wake_truncation_changes_the_lco_amplitude_by_less_than_one_percent(tmp_path):
    """Issue 5's wake-length criterion: doubling the paper case's wake (60 -> 120 rows) changes the tip's
    limit-cycle amplitude by < 1 % (measured 0.12 %; docs/paper_case.md)."""
    amps = {}
    for rows in (aeroelastic.PAPER_WAKE_ROWS, 2 * aeroelastic.PAPER_WAKE_ROWS):
        c = paper_case(44.0, model="corotational", t_end=3.0, wake_rows=rows)
        c["output"] = {"plots": False, "vtu": False}
        amps[rows] = run_case(c, out=tmp_path / f"w{rows}", progress=False)["lco_amplitude"][2]
    a0, a1 = amps.values()
    print(f"wake {list(amps)} rows: tip amplitude {a0:.6f} / {a1:.6f} m ({(a0 - a1) / a1:+.2%})")
    assert abs(a0 - a1) / a1 < 0.01


@pytest.mark.slow
def test_a_small_negative_incidence_puts_the_cycle_on_the_negative_side(tmp_path):
    """The paper's "out-of-plane displacement presents an oscillatory motion in the negative direction"
    (§5.2, fig. 14 at (0.5c, 0.75b)). At alpha = 0 this model is symmetric in z and its cycle is centred
    on w = 0; at alpha = -0.07 deg (``DEMO_ALPHA_DEG``, a mounting tolerance) the 44 m/s cycle persists
    and at (0.5c, 0.75b) lies below w = 0 (measured over 2.25-3 s: mean -2.19 mm, half peak-to-peak
    1.81 mm; tip 4.9 mm against 6.0 mm at alpha = 0). A larger static offset stiffens the plate out of
    flutter: at -0.2 deg the oscillation decays (docs/paper_case.md, "Which side w oscillates on")."""
    from corofsi.studies.paper import DEMO_ALPHA_DEG

    runs = {}
    for alpha, t_end in ((0.0, 3.0), (DEMO_ALPHA_DEG, 3.0), (-0.2, 2.0)):
        c = paper_case(44.0, t_end=t_end, alpha_deg=alpha)
        c["output"] = {"plots": False, "vtu": False}
        runs[alpha] = run_case(c, out=tmp_path / f"alpha{alpha:g}", progress=False)
    mid0 = runs[0.0]["monitors"][1]
    assert abs(mid0["mean_w_last_quarter"]) < 0.15 * mid0["lco_amplitude"]  # centred at alpha = 0
    s = runs[DEMO_ALPHA_DEG]
    mid = s["monitors"][1]
    mean, amp = mid["mean_w_last_quarter"], mid["lco_amplitude"]
    print(f"alpha {DEMO_ALPHA_DEG}: (0.5c, 0.75b) {mean:.5f} +- {amp:.5f} m")
    assert s["response"] == "lco"
    assert mean < -amp  # the whole cycle below w = 0
    assert s["monitors"][2]["mean_w_last_quarter"] < 0.0
    assert 0.6 * LCO_TIP < s["lco_amplitude"][2] < runs[0.0]["lco_amplitude"][2]  # smaller, not gone
    assert runs[-0.2]["response"] == "damped"


@pytest.mark.slow
def test_a_small_start_is_seen_settling_and_its_cycle_is_predicted(tmp_path):
    """Started at 0.2 mm in mode 2 the corotational plate is still growing after 3 s (envelope ζ below
    -0.003, which alone reads "divergent"), but its rate of growth is running out: the Stuart-Landau fit
    of the envelope classifies it lco and predicts the cycle the paper case reaches (tip 6.0 mm) while
    the tip is still at 5.2 mm (measured: envelope ζ -0.025, predicted 5.86 mm)."""
    c = paper_case(44.0, t_end=3.0, initial_mode=2, amplitude=0.0002)
    c["output"] = {"plots": False, "vtu": False}
    s = run_case(c, out=tmp_path / "small", progress=False)
    assert s["status"] == "ok" and s["response_monitor"] == "tip"
    assert s["envelope_damping"] < -0.003
    assert s["response"] == "lco"
    assert s["lco_amplitude"][2] < 0.9 * LCO_TIP
    print(f"small start: tip {s['lco_amplitude'][2]:.5f} m, predicted {s['lco_amplitude_predicted']:.5f} m")
    assert s["lco_amplitude_predicted"] == pytest.approx(LCO_TIP, rel=0.05)


@pytest.mark.slow
def test_the_limit_cycles_lie_on_a_hopf_branch_from_the_linear_flutter_speed(tmp_path):
    """Past flutter the corotational plate's cycle grows like sqrt(V - V_H) (a supercritical Hopf
    bifurcation); the branch through the 42, 43, 44 m/s cycles must start at the linear flutter speed of
    the same discretisation (the discrete flutter analysis, 40.96 m/s) within 1 % (issue 10, item 4).
    Measured: 3.36, 4.81, 5.99 mm (Stuart-Landau predictions), onset 41.09 m/s (+0.31 %); through 43, 44,
    46 m/s the onset is 41.35 m/s (+0.95 %: A^2 is linear in V only near the onset)."""
    from corofsi.analysis.sweep import paper_sweep_case

    linear = _discrete_flutter()
    speeds = [42.0, 43.0, 44.0]
    c = paper_sweep_case(speeds, model="corotational", t_end=4.0, initial_mode=2, amplitude=0.005, workers=2)
    c["output"] = {"plots": True, "vtu": False}
    s = run_case(c, out=tmp_path, progress=False)
    assert s["responses"] == ["lco", "lco", "lco"]
    amps = np.asarray(s["lco_amplitude"])
    assert np.all(np.diff(amps) > 0)
    print(
        f"LCO amplitudes {amps}, predicted {s['lco_amplitude_predicted']}, onset {s['hopf_onset_speed']}, "
        f"linear flutter {linear['flutter_speed']}"
    )
    assert s["hopf_onset_speed"] == pytest.approx(linear["flutter_speed"], rel=0.01)
    assert (tmp_path / "lco_amplitude.png").stat().st_size > 5000


@pytest.mark.slow
def test_the_demo_cycle_is_converged_in_dt(tmp_path):
    """Issue 10, item 5: the demo's 44 m/s limit cycle (paper_case(), 2 s) at its dt = dx / V and at dt / 2
    (the wake's length kept: twice the rows): tip amplitude within 3 %, frequency within 0.5 % (measured
    6.021 / 5.958 mm, +1.05 %; 5.064 / 5.062 Hz; docs/paper_case.md)."""
    runs = []
    for refine in (1, 2):
        c = paper_case(wake_rows=aeroelastic.PAPER_WAKE_ROWS * refine)
        c["analysis"]["dt"] = A / 13 / 44.0 / refine
        c["output"] = {"plots": False, "vtu": False}
        runs.append(run_case(c, out=tmp_path / f"dt{refine}", progress=False))
    (a1, f1), (a2, f2) = ((s["lco_amplitude"][2], s["lco_frequency_hz"]) for s in runs)
    print(f"dt, dt/2: tip {a1:.6f} / {a2:.6f} m ({a1 / a2 - 1:+.2%}), {f1:.4f} / {f2:.4f} Hz")
    assert all(s["response"] == "lco" for s in runs)
    assert abs(a1 / a2 - 1) < 0.03
    assert abs(f1 / f2 - 1) < 0.005
    assert a1 == pytest.approx(LCO_TIP, rel=0.05)


def test_the_short_record_note_spares_a_motion_that_died_out():
    """No caveat where the record is decided: motion died out (or never began), or two cycles or more
    in its last half; a caveat where motion is left but fewer than two cycles show its trend."""
    t = np.linspace(0.0, 1.0, 101)
    f = np.array([5.0, 12.0])

    def trend(cycles, final, peak):
        return ResponseTrend(0.0, 0.0, 0.0, final, peak, cycles)

    assert aeroelastic.short_record_note(t, trend(0, 1e-9, 1e-3), f, "damped") is None  # died out
    assert aeroelastic.short_record_note(t, trend(0, 0.0, 0.0), f, "damped") is None  # never moved
    assert aeroelastic.short_record_note(t, trend(5, 1e-3, 2e-3), f, "lco") is None  # decided by the trend
    note = aeroelastic.short_record_note(t, trend(1, 1e-3, 2e-3), f, "lco")
    assert note is not None and "1 cycle(s)" in note and "at least 0.8 s" in note  # 4 / 5 Hz
    note = aeroelastic.short_record_note(t[:3], None, f, "damped")
    assert note is not None and note.startswith("3 samples")
