"""Static throughput of vlm-core's bound-lattice kernels per CPU model (llvm-mca), for the CPUs this
machine is not: cycles per target-edge pair of each build's innermost loop.

    python tools/mca_kernels.py [--cpu sapphirerapids --cpu znver3 ...]

Builds vlm-core's assembly (``cargo rustc --release -p vlm-core --lib -- --emit asm``), finds the
innermost loops of the kernels below and runs ``llvm-mca -mcpu=<cpu>`` on each (200 iterations of
the loop body as a steady-state block; llvm-mca assumes L1 hits and no branch misses):

- ``ring-grid distances``: |P - R| at 4 (V3, AVX2) or 8 (V4, AVX-512) grid points, one root each;
- ``ring-grid edges``: one division per edge, 4 or 8 edges (influence: the normal wash stored;
  loads: the velocity summed), the cut-off core;
- ``avx512 normal wash`` / ``avx512 induced``: the hand-written AVX-512 segment kernels
  (``biot_savart::avx512``), one segment at 8 (16) targets, roots and the division by
  ``rsqrt14`` and a Newton step; what the AVX-512 path ran for a deforming lattice before the
  ring-grid kernels.

A ring costs about one grid point and two edges (13 x 30: 434 points, 823 edges, 390 rings), so
per ring and target: ring grid ``distances + 2 edges``, segment kernels ``2 edges``.

This is a model, not a measurement: it is how the AVX-512 build was sized on a machine without
AVX-512 (see benches/README). Needs llvm-mca (Debian: ``llvm``).
"""

from __future__ import annotations

import argparse
import collections
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FUNCTIONS = {
    "V3": "pulp3x862v32V39vectorize",
    "V4": "pulp3x862v42V49vectorize",
    "avx512 normal wash": "avx51217normal_wash_chunk",
    "avx512 induced": "avx51213induced_chunk",
}


def build_asm() -> list[str]:
    """vlm-core's release assembly, one line per entry."""
    deps = os.path.join(ROOT, "target", "release", "deps")
    subprocess.run(
        ["cargo", "rustc", "-q", "--release", "-p", "vlm-core", "--lib", "--", "--emit", "asm",
         "-C", "debuginfo=0"],
        cwd=ROOT, check=True,
    )
    # Cargo skips the compile when the sources and flags are unchanged; the newest file is then
    # still the current build's.
    path = max(glob.glob(os.path.join(deps, "vlm_core-*.s")), key=os.path.getmtime)
    with open(path) as f:
        return f.read().split("\n")


def loops(lines: list[str]):
    """(function, body) of every loop: a label and a later backward jump to it."""
    func, labels = None, {}
    for i, line in enumerate(lines):
        if re.match(r"^_ZN\S+:$", line):
            func, labels = line[:-1], {}
        m = re.match(r"^(\.LBB\S+):", line)
        if m:
            labels[m.group(1)] = i
        m = re.match(r"^\s+j\w+\s+(\.LBB\S+)", line)
        if m and func and m.group(1) in labels:
            start = labels[m.group(1)]
            raw = lines[start + 1 : i + 1]
            body = [x.strip() for x in raw if x.strip() and not x.strip().startswith((".", "#"))]
            inner_labels = sum(1 for x in raw if re.match(r"^\.LBB\S+:", x))
            yield func, body, inner_labels


def classify(kind: str, body: list[str], inner_labels: int) -> tuple[str, int, int] | None:
    """The kernel a loop is, the f64 lanes it handles per iteration and its count of additions
    (the cut-off core's loop has the fewest: the smoothed core adds σ²|r0|²), or None."""
    ops = collections.Counter(x.split()[0] for x in body)
    stores = sum(1 for x in body if x.startswith("vmovupd") and x.endswith(")"))
    adds = ops["vaddpd"]
    if kind in ("V3", "V4"):
        lanes = 8 if kind == "V4" else 4
        # The ring-grid loops read their operands as rows (vmovupd), never broadcast.
        if inner_labels or ops["vbroadcastsd"]:
            return None
        if ops["vsqrtpd"] == 1 and not ops["vdivpd"] and stores == 4 and len(body) < 20:
            return f"ring-grid distances {kind}", lanes, adds
        if ops["vdivpd"] == 1 and not ops["vsqrtpd"] and ops["vmovupd"] >= 8 and len(body) < 60:
            task = "influence" if stores else "loads"
            return f"ring-grid edges {kind} ({task})", lanes, adds
        return None
    if kind == "avx512 normal wash" and ops["vrsqrt14pd"] == 3 and ops["vmovhpd"] == 4:
        return kind, 8, adds
    if kind == "avx512 induced" and ops["vrsqrt14pd"] == 6 and inner_labels == 0:
        return kind, 16, adds
    return None


def mca(body: list[str], cpu: str) -> float:
    """llvm-mca's cycles per iteration of `body` on `cpu`."""
    keep = [x for x in body if not re.match(r"^(j\w+|cmpq)\b", x) and "(%rsp)" not in x]
    with tempfile.NamedTemporaryFile("w", suffix=".s", delete=False) as f:
        f.write("\n".join(keep) + "\n")
    try:
        out = subprocess.run(
            ["llvm-mca", f"-mcpu={cpu}", "-iterations=200", f.name],
            capture_output=True, text=True, check=True,
        ).stdout
    finally:
        os.remove(f.name)
    return float(re.search(r"Total Cycles:\s+(\d+)", out).group(1)) / 200


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cpu", action="append", help="llvm-mca -mcpu (repeatable)")
    args = parser.parse_args()
    cpus = args.cpu or ["sapphirerapids", "znver3"]
    if shutil.which("llvm-mca") is None:
        print("llvm-mca not found (Debian: apt install llvm)", file=sys.stderr)
        return 1
    found: dict[str, list[tuple[int, int, list[str]]]] = collections.defaultdict(list)
    for func, body, inner in loops(build_asm()):
        for kind, needle in FUNCTIONS.items():
            if needle in func:
                c = classify(kind, body, inner)
                if c:
                    found[c[0]].append((c[2], c[1], body))
    print(f"{'kernel':34s} {'loops':>5s} " + " ".join(f"{c:>16s}" for c in cpus))
    for name in sorted(found):
        fewest = min(a for a, _, _ in found[name])
        cut_off = [(lanes, b) for a, lanes, b in found[name] if a == fewest]
        row = []
        for cpu in cpus:
            try:
                per = sorted(mca(b, cpu) / lanes for lanes, b in cut_off)
                row.append(f"{per[len(per) // 2]:16.2f}")
            except subprocess.CalledProcessError:
                row.append(f"{'n/a (no ISA)':>16s}")
        print(f"{name:34s} {len(cut_off):5d} " + " ".join(row))
    print("cycles per lane element (median over the cut-off core's loops); per ring and target: "
          "ring grid = distances + 2 x edges, segment kernels = 2 x their entry")
    return 0


if __name__ == "__main__":
    sys.exit(main())
