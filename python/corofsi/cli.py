"""The ``corofsi`` command (also ``python -m corofsi``)::

    corofsi run CASE.toml --out DIR [--no-progress] [--resume] [--scheduler ADDRESS]
    corofsi demo [--out DIR] [--no-progress] [--quick] [--calibration {converged,paper-discretisation}]
    corofsi --version      (with the kernel build this CPU runs: portable, avx2, avx512 or neon)

Exit status: 0 when the run finished (status "ok", or "diverged": a divergent response is a result);
1 when it did not converge or failed; 2 for an invalid case or command line (one line on stderr that
names the key and the value); 130 on Ctrl-C (the run directory keeps what was computed).
"""

from __future__ import annotations

import argparse
import gc
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from corofsi.errors import CaseError, CorofsiError

__all__ = ["DEMO_PLATE", "main"]

PAPER_FREQUENCIES_HZ = (2.99, 7.28, 19.05, 24.27)
"""f1..f4 of the paper's 8×8 cantilevered aluminium plate (Relvas & Suleman §5.2)."""

# The paper prints neither the plate's size nor its thickness. A square aluminium plate with
# a = 0.3 m and h chosen so that Leissa's λ1 = 3.4917 gives f1 = 2.99 Hz:
# f1 = λ1 h / (2π a²) · sqrt(E / (12 (1 − ν²) ρ))  →  h = 3.143e-4 m (shared/reference/benchmarks.md §A).
_A = 0.3
_H = 2.99 * 2 * 3.141592653589793 * _A**2 / (3.4917 * (70.0e9 / (12 * (1 - 0.3**2) * 2700.0)) ** 0.5)

DEMO_PLATE: dict[str, Any] = {
    "name": "paper-plate",
    "structure": {
        "length_x": _A,
        "length_y": _A,
        "nx": 8,
        "ny": 8,
        "thickness": _H,
        "E": 70.0e9,
        "nu": 0.3,
        "rho": 2700.0,
        "model": "linear",
        "fix": [{"edge": "ymin", "dofs": ["u", "v", "w", "rx", "ry", "rz"]}],
    },
    "monitor": [{"at": [0.75 * _A, 0.75 * _A]}, {"at": [0.5 * _A, 0.75 * _A]}, {"at": [_A, _A]}],
}
"""The paper's plate (8×8 elements, clamped at its root y = 0), as a case dict without [analysis]."""


def _kernels_line() -> str:
    """``kernels: avx2 (available: portable, avx2)``, or why ``COROFSI_KERNELS`` cannot be honoured."""
    try:
        from corofsi._core import kernel_path, kernel_paths_available
    except ImportError as exc:
        return f"kernels: unavailable ({exc})"
    available = ", ".join(kernel_paths_available())
    try:
        return f"kernels: {kernel_path()} (available: {available})"
    except CorofsiError as exc:
        return f"kernels: {exc}"


def _parser() -> argparse.ArgumentParser:
    from corofsi import __version__

    p = argparse.ArgumentParser(
        prog="corofsi",
        description="Nonlinear aeroelasticity of plate-type wings.",
    )
    p.add_argument("--version", action="version", version=f"corofsi {__version__} ({_kernels_line()})")
    sub = p.add_subparsers(dest="command", required=True, metavar="{run,demo}")
    r = sub.add_parser("run", help="run a case file", description="Run a case file (see shared/CASES.md).")
    r.add_argument("case", type=Path, help="the case file (TOML)")
    r.add_argument("--out", type=Path, default=None, help="results directory [out/<case file name>]")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--resume", action="store_true", help="continue a killed run from DIR/history.h5")
    r.add_argument("--scheduler", metavar="ADDRESS", default=None, help="Dask scheduler for a sweep")
    d = sub.add_parser(
        "demo",
        help="the paper's aeroelastic plate case with built-in defaults",
        description="Run the paper's cantilevered aluminium plate case with built-in defaults.",
    )
    d.add_argument("--out", type=Path, default=Path("demo"), help="results directory [demo]")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.add_argument(
        "--quick",
        action="store_true",
        help="only the 44 m/s case and its linear flutter analysis (no companion runs for figs. 12-18)",
    )
    d.add_argument(
        "--calibration",
        choices=("converged", "paper-discretisation"),
        default="converged",
        help="how the paper's plate is sized: f1 and V_f of the converged model [converged], or on the "
        "paper's own discretisation with the former loads (docs/paper_case.md)",
    )
    return p


def _fmt(x: Any) -> str:
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def report(summary: dict[str, Any]) -> str:
    """A few lines for the terminal: status, time, the headline results, where the files are."""
    lines = [
        f"{summary['analysis']} '{summary['name']}': {summary['status']} in {summary['wall_time_s']:.2f} s"
        + (f" — {summary['message']}" if summary.get("message") else "")
    ]
    if "frequencies_hz" in summary:
        lines.append("  frequencies [Hz]: " + ", ".join(f"{f:.4g}" for f in summary["frequencies_hz"]))
    if "max_abs_w" in summary:
        lines.append(f"  max |w| = {summary['max_abs_w']:.4g} m")
    keys = (
        "energy_drift",
        "response",
        "flutter_speed",
        "flutter_frequency_hz",
        "CL",
        "CDi",
        "CMy",
        "lift_effectiveness",
        "divergence_speed_estimate",
    )
    if summary.get("analysis") == "flutter":
        lines.extend(_flutter_report(summary))  # its flutter speed and frequency in words, with the rest
    else:
        lines.extend(f"  {key} = {_fmt(summary[key])}" for key in keys if summary.get(key) is not None)
    for m in summary.get("monitors", []):
        at = ", ".join(f"{c:g}" for c in m["at"])
        vals = "  ".join(f"{k} = {_fmt(v)}" for k, v in m.items() if k not in ("at", "name"))
        lines.append(f"  monitor ({at}): {vals}")
    lines.append(f"  results in {summary['out']}")
    return "\n".join(lines)


def _flutter_report(summary: dict[str, Any]) -> list[str]:
    """A flutter analysis in words: the flutter speed, frequency and branch, the divergence speed, which
    comes first in the searched range, what it was linearised about, and which lattice each number is
    on (``analysis/flutter.py``'s summary)."""
    lo, hi = summary.get("speed_range") or (None, None)
    searched = f"{lo:g}-{hi:g} m/s" if lo is not None and hi is not None else "the searched range"

    def speeds(d: dict[str, Any]) -> str:
        vf, ff, vd = d.get("flutter_speed"), d.get("flutter_frequency_hz"), d.get("divergence_speed")
        flutter = (
            f"flutter {vf:.2f} m/s at {ff:.3f} Hz" if vf is not None and ff is not None else "no flutter"
        )
        return flutter + (f", divergence {vd:.2f} m/s" if vd is not None else ", no divergence")

    vf, ff = summary.get("flutter_speed"), summary.get("flutter_frequency_hz")
    mode, vd = summary.get("flutter_mode"), summary.get("divergence_speed")
    rows: list[tuple[str, str]] = []
    if vf is not None and ff is not None:
        branch = f", the branch of structural mode {mode}" if mode is not None else ""
        rows.append(("flutter speed", f"{vf:.2f} m/s at {ff:.3f} Hz{branch}"))
    else:
        rows.append(("flutter speed", f"none in {searched}"))
    rows.append(("divergence speed", f"{vd:.2f} m/s" if vd is not None else f"none in {searched}"))
    first = summary.get("first_instability")
    if first == "divergence" and vf is not None:
        rows.append(("first instability", "divergence: the plate diverges before it flutters"))
    elif first is not None:
        rows.append(("first instability", f"{first}, in {searched}"))
    else:
        rows.append(("first instability", f"none: stable over {searched}"))
    how = [f"{summary['method']} method"] if summary.get("method") else []
    if summary.get("linearised_about"):
        how.append(f"linearised about the {summary['linearised_about']}")
    if how:
        rows.append(("model", ", ".join(how)))
    tips = summary.get("equilibrium_tip_deflection_m")
    if tips and summary.get("speeds"):
        at = ", ".join(f"{1e3 * w:.3g} mm at {v:g}" for v, w in zip(summary["speeds"], tips, strict=False))
        rows.append(("equilibrium", f"tip deflection {at} m/s"))
    if summary.get("uncoupled_modes"):
        modes = ", ".join(str(k) for k in summary["uncoupled_modes"])
        rows.append(("uncoupled modes", f"{modes} (in-plane: unseen by the flat lattice, never flutter)"))
    if summary.get("reported_lattice"):
        rows.append(("lattice", summary["reported_lattice"]))
    lines = [f"  {label:<18}{text}" for label, text in rows]
    if summary.get("lattice_extrapolation"):
        for d in summary.get("lattices", []):
            lines.append(f"    on {d['panels'][0]} x {d['panels'][1]}: {speeds(d)}")
    return lines


def _run(args: argparse.Namespace) -> int:
    from corofsi.analysis import run_case

    out = args.out if args.out is not None else Path("out") / args.case.stem
    summary = run_case(
        args.case, out=out, progress=not args.no_progress, resume=args.resume, scheduler=args.scheduler
    )
    print(report(summary))
    return 0 if summary["status"] in ("ok", "diverged") else 1


AEROELASTIC_MODULES = (
    "corofsi.studies.paper",
    "corofsi.nonlinear",
    "corofsi.aero",
    "corofsi.coupling",
)
"""What the aeroelastic demo needs: the paper study (and with it the runner), the corotational dynamics,
the flow, the coupling."""


def _aeroelastic_paper_demo() -> Any | None:
    """The paper study's demo (``corofsi.studies.paper.paper_demo``), when this build has everything it
    needs."""
    import importlib

    try:
        modules = [importlib.import_module(name) for name in AEROELASTIC_MODULES]
    except ImportError:
        return None
    paper_demo = getattr(modules[0], "paper_demo", None)
    return paper_demo if callable(paper_demo) else None


def _flutter_line(s: dict[str, Any]) -> str:
    """The linear flutter analysis beside the march: its flutter speed and frequency, and on what."""
    vf, ff = s.get("flutter_speed"), s.get("flutter_frequency_hz")
    what = (
        "the march's lattice and dt (discrete)"
        if s.get("method") == "discrete"
        else "continuous, lattice extrapolated"
        if s.get("lattice_extrapolation")
        else "continuous"
    )
    head = f"  linear flutter, {what}:"
    if vf is None:
        return f"{head} none in the speed range ({s.get('status')})"
    return f"{head:<58} {vf:6.2f} m/s at {ff:.3f} Hz   ({s['out']})"


def _companion_line(s: dict[str, Any]) -> str:
    """One line per companion run: its response, the tip's cycle and where (0.5c, 0.75b) oscillates."""
    mons = s.get("monitors", [])
    nan = float("nan")
    tip = mons[-1].get("lco_amplitude", nan) if mons else nan
    mid = mons[1] if len(mons) > 1 else {}
    mean, amp = mid.get("mean_w_last_quarter", nan), mid.get("lco_amplitude", nan)
    return (
        f"  {s.get('name', '?'):<44} {s.get('response', '?'):<9} tip ±{1e3 * tip:6.2f} mm"
        f"   w(0.5c, 0.75b) {1e3 * mean:+6.2f} ± {1e3 * amp:5.2f} mm"
    )


def demo(
    out: Path, progress: bool = True, quick: bool = False, calibration: str = "converged"
) -> list[dict[str, Any]]:
    """``corofsi demo``: the paper's section 5.2 (the 44 m/s case and, unless ``quick``, its companion
    runs and figures 12-18) when the aeroelastic analysis is available; otherwise the paper's 8×8
    cantilevered aluminium plate, modal and static. Says which."""
    from corofsi.analysis import run_case

    paper_demo = _aeroelastic_paper_demo()
    if paper_demo is not None:
        what = "the 44 m/s case" if quick else "the 44 m/s case, then the companion runs of figs. 12-18"
        print(
            f"corofsi demo: the paper's aeroelastic plate case (Relvas & Suleman, section 5.2): {what}",
            flush=True,
        )
        summaries = paper_demo(out, progress=progress, companions=not quick, calibration=calibration)
        print(report(summaries[0]))
        flutter = [s for s in summaries if s.get("analysis") == "flutter"]
        for s in flutter:
            print(_flutter_line(s))
        marches = [s for s in summaries[1:] if s.get("analysis") != "flutter"]
        if marches:
            print("companion runs (response; over the last quarter: the tip's half peak-to-peak, and the")
            print("mean ± half peak-to-peak of w at (0.5c, 0.75b)):")
            for s in marches:
                print(_companion_line(s))
            print(f"figures 16-18 and the side of oscillation: {out}/fig*.png")
        return list(summaries)

    print(
        "corofsi demo: the aeroelastic analysis is not available in this build yet, so this demo runs the\n"
        f"paper's 8x8 cantilevered aluminium plate instead (a = {_A} m, h = {_H * 1e3:.4f} mm, E = 70 GPa,\n"
        "nu = 0.3, rho = 2700 kg/m^3, clamped at y = 0): a modal analysis and a static one under 1 Pa.",
        flush=True,
    )
    modal_case = dict(DEMO_PLATE, name="paper-plate-modal", analysis={"type": "modal", "modes": 6})
    modal = run_case(modal_case, out=Path(out) / "modal", progress=progress)
    print(report(modal))
    pairs = zip(modal["frequencies_hz"], PAPER_FREQUENCIES_HZ, strict=False)
    print(
        "  paper f1..f4 [Hz]: "
        + ", ".join(f"{p:.4g} (here {f:.4g}, {100 * (f - p) / p:+.1f} %)" for f, p in pairs)
    )
    static_case = dict(
        DEMO_PLATE,
        name="paper-plate-static",
        loads={"pressure": [{"value": 1.0}]},
        analysis={"type": "static"},
    )
    static = run_case(static_case, out=Path(out) / "static", progress=progress)
    print(report(static))
    return [modal, static]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``corofsi`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        summaries = demo(
            args.out, progress=not args.no_progress, quick=args.quick, calibration=args.calibration
        )
        return 0 if all(s["status"] in ("ok", "diverged") for s in summaries) else 1
    except CaseError as exc:
        print(f"corofsi: invalid case: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "corofsi: interrupted; the results directory keeps what was computed (--resume)", file=sys.stderr
        )
        return 130
    except (CorofsiError, OSError) as exc:
        print(f"corofsi: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    except ImportError as exc:  # a part of corofsi missing from this build
        print(f"corofsi: this build cannot run it ({exc})", file=sys.stderr)
        return 1
    except Exception:  # a bug: keep the traceback for the report
        traceback.print_exc()
        print("corofsi: internal error (please report it with the traceback above)", file=sys.stderr)
        return 1


def console() -> None:
    """The ``corofsi`` command and ``python -m corofsi``: :func:`main` on ``sys.argv``, then exit the
    process with its status.

    Everything still alive is first frozen out of the garbage collector (``gc.freeze``): the interpreter's
    shutdown then leaves those objects to the operating system instead of tracing them all once more —
    ~0.1 s of a 2 s run once numpy, h5py and matplotlib are loaded (~0.015 s frozen). Nothing is
    skipped: the atexit handlers run, modules are torn down, files were closed by the runs. Only the
    process's entry point does this; :func:`main` called from Python leaves the collector alone.
    """
    status = main()
    gc.freeze()
    sys.exit(status)


if __name__ == "__main__":
    console()
