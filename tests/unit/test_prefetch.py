"""corofsi._prefetch: a module imported on a background thread (matplotlib during a march), and the
imports an ``aero`` run needs before its march."""

from __future__ import annotations

import importlib
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest
from corofsi._prefetch import SWITCH_INTERVAL_S, Prefetch


@pytest.fixture
def package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A scratch directory on sys.path for throw-away modules (removed from sys.modules afterwards)."""
    monkeypatch.syspath_prepend(str(tmp_path))
    before = set(sys.modules)
    yield tmp_path
    for name in set(sys.modules) - before:
        del sys.modules[name]


def test_the_module_is_imported_on_another_thread(package: Path):
    (package / "prefetch_ok.py").write_text(
        "import threading\nTHREAD = threading.current_thread().name\n", encoding="utf-8"
    )
    before = sys.getswitchinterval()
    with Prefetch("prefetch_ok") as p:
        assert sys.getswitchinterval() == pytest.approx(min(before, SWITCH_INTERVAL_S))
        p.wait()
        assert "prefetch_ok" in sys.modules
        assert sys.getswitchinterval() == pytest.approx(before)
    mod = importlib.import_module("prefetch_ok")
    assert mod.THREAD == "prefetch prefetch_ok" != threading.current_thread().name


def test_a_failed_import_raises_again_in_the_callers_thread_and_prints_nothing(
    package: Path, capfd: pytest.CaptureFixture[str]
):
    (package / "prefetch_bad.py").write_text("raise RuntimeError('broken on purpose')\n", encoding="utf-8")
    with Prefetch("prefetch_bad") as p:
        p.wait()
    assert "prefetch_bad" not in sys.modules
    with pytest.raises(RuntimeError, match="broken on purpose"):
        importlib.import_module("prefetch_bad")
    assert "broken on purpose" not in capfd.readouterr().err


def test_an_import_during_the_prefetch_waits_for_it(package: Path):
    """The caller importing the module before ``wait`` blocks on the module lock: one module, loaded
    once, never a half-initialised one."""
    (package / "prefetch_slow.py").write_text(
        "import time\ntime.sleep(0.3)\nLOADS = globals().get('LOADS', 0) + 1\nDONE = True\n", encoding="utf-8"
    )
    with Prefetch("prefetch_slow"):
        mod = importlib.import_module("prefetch_slow")
        assert mod.DONE and mod.LOADS == 1


def test_nothing_starts_when_disabled_or_already_imported(package: Path):
    (package / "prefetch_never.py").write_text("X = 1\n", encoding="utf-8")
    before = sys.getswitchinterval()
    for p in (Prefetch("prefetch_never", enabled=False), Prefetch("json")):
        assert p._thread is None and sys.getswitchinterval() == before
        p.wait()
    assert "prefetch_never" not in sys.modules


def test_an_exception_in_the_block_restores_the_switch_interval_without_waiting(package: Path):
    (package / "prefetch_slow2.py").write_text("import time\ntime.sleep(0.5)\n", encoding="utf-8")
    before = sys.getswitchinterval()
    with pytest.raises(KeyError), Prefetch("prefetch_slow2") as p:
        raise KeyError("the march failed")
    assert sys.getswitchinterval() == pytest.approx(before)
    assert p._thread is not None  # not joined: a failed run does not wait for the figures' import
    p.wait()


def test_an_aero_run_imports_neither_matplotlib_nor_urllib_before_its_march():
    """What ``corofsi run`` of an aero case imports before the march: matplotlib comes later (prefetched
    during the march), and the VTU writer does without xml.sax.saxutils (urllib.request, http, ssl)."""
    code = textwrap.dedent(
        """
        import sys
        import corofsi.cli, corofsi.analysis, corofsi.analysis.aero, corofsi.output
        print(" ".join(m for m in ("matplotlib", "urllib.request", "http.client", "xml.sax.saxutils")
                       if m in sys.modules))
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.split() == []
