"""The run's progress (gelfem/progress.py): simulated time as a share of time.end on a log
scale, slab, Newton iterations, slab length and ETA; one updating line in a terminal, plain
lines otherwise, nothing from the Python API unless asked, and never the form compiler's
build logs."""

import io
import math
import os
import re
import subprocess
import sys

import pytest

from conftest import ROOT
from gelfem import progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def _geometric_run(bar, end=1e5, dt0=1.0, ratio=1.3):
    bar.start(end, dt0)
    t, dt, k = 0.0, dt0, 0
    while t < end:
        k += 1
        dt = min(dt, end - t)
        t += dt
        bar.update(t, k, 3, dt, "min c = 0.41 mM")
        dt *= ratio
    bar.close()
    return k


def test_log_fraction_is_half_at_the_geometric_middle():
    # log(1 + t/dt0) / log(1 + end/dt0): with dt0 = 1 s and end = 1e6 s, t = 999 s is half
    assert progress.log_fraction(999.0, 1e6, 1.0) == pytest.approx(0.5, abs=1e-6)
    assert progress.log_fraction(0.0, 1e6, 1.0) == 0.0
    assert progress.log_fraction(1e6, 1e6, 1.0) == 1.0
    assert progress.log_fraction(5.0, math.inf, 1.0) is None


def test_plain_lines_in_a_log_file(monkeypatch):
    """Not a terminal: one line every 10 slabs and at the end, with the share of the end,
    slab, Newton, dt and (before the end) an ETA; no carriage returns."""
    monkeypatch.setattr(progress, "SECONDS", 1e9)  # lines by slab count only
    out = io.StringIO()
    with progress.shown(True):
        slabs = _geometric_run(progress.bar(out))
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    numbers = [int(re.match(r"\s+slab\s+(\d+)\s", ln).group(1)) for ln in lines]
    assert numbers == list(range(10, slabs, 10)) + [slabs]
    assert all("Newton 3" in ln and "dt =" in ln and "log scale" in ln for ln in lines)
    shares = [int(re.search(r"\((\d+)% of 100000 s", ln).group(1)) for ln in lines]
    assert shares == sorted(shares) and shares[-1] == 100 and 20 < shares[0] < 50
    assert all("ETA" in ln for ln in lines[:-1]) and "ETA" not in lines[-1]


def test_a_step_and_its_iterations_are_named_by_the_runner(monkeypatch):
    """The discrete elements' bar counts chemical steps and their coupling passes, not slabs
    and Newton iterations."""
    monkeypatch.setattr(progress, "SECONDS", 1e9)
    out = io.StringIO()
    with progress.shown(True):
        _geometric_run(progress.bar(out, step="step", iterations="passes"))
    lines = out.getvalue().splitlines()
    assert lines and all(re.match(r"\s+step\s+\d+\s+t =", ln) and "passes 3" in ln for ln in lines)
    assert "slab" not in out.getvalue() and "Newton" not in out.getvalue()


def test_one_updating_line_in_a_terminal():
    out = Terminal()
    with progress.shown(True):
        _geometric_run(progress.bar(out))
    text = out.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")  # one line, rewritten with \r
    assert text.count("\r") >= 2  # redrawn in place (tqdm: at most every 0.1 s)
    last = text.rstrip("\n").split("\r")[-1]
    assert "100%" in last and "t = 1e+05 s of 1e+05 s" in last and "Newton 3" in last and "ETA" in last


def test_quiet_unless_shown_and_on_other_ranks(monkeypatch):
    assert isinstance(progress.bar(io.StringIO()), progress.Quiet) and not progress.is_shown()
    with progress.shown(True):
        assert isinstance(progress.bar(), progress.Bar)
        monkeypatch.setattr(progress, "_rank", lambda: 1)
        assert not isinstance(progress.bar(), progress.Bar)
    assert not progress.is_shown()


API_SCRIPT = """
import gelfem
from gelfem import scene as scn
fe = scn.parse({
    "model": "chemo-electric",
    "geometry": {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half",
                 "growth": 1.3, "bulk_size": 2.5e-4},
    "time": {"end": 1.0}, "output": {"png": False, "xdmf": False}})
gelfem.run(fe)
print("QUIET-END", flush=True)
gelfem.run(fe, progress=True)
print("FE-END", flush=True)
gel = fe.with_(model="electroneutral")
gelfem.run(gel, progress=True)
print("GEL-END", flush=True)
de = scn.parse({
    "model": "discrete-element",
    "geometry": {"dim": 2, "mesh": %(mesh)r, "symmetry": "quarter"},
    "time": {"end": 1000.0}, "discrete": {"chem_steps": 12}, "output": {"png": False}})
gelfem.run(de, progress=True)
"""


def test_api_is_quiet_by_default_and_shows_every_level_when_asked(tmp_path):
    """On a fresh JIT cache (dolfinx 0.5 logs every build at INFO): progress=False prints no
    progress and no build logs; progress=True shows the finite-element, gel-only and DE
    runs' progress, each ending at 100 %."""
    script = API_SCRIPT % {"mesh": str(ROOT / "meshes" / "fiber_quarter.msh")}
    env = dict(os.environ, PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(tmp_path / "cache"))
    p = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=900
    )
    assert p.returncode == 0, p.stderr[-3000:]
    assert "build_ext" not in p.stderr + p.stdout and "gcc" not in p.stderr + p.stdout
    assert any(f.suffix == ".so" for f in (tmp_path / "cache").rglob("*"))  # compiled here
    quiet, fe, gel, de = re.split(r"(?:QUIET|FE|GEL)-END\n", p.stdout)
    assert "slab" not in quiet and "step" not in quiet and "mesh" not in quiet
    for part, word in ((fe, "slab"), (gel, "slab"), (de, "step")):  # DE: chemical steps
        last = [ln for ln in part.splitlines() if re.match(rf"\s+{word}\s+\d+", ln)][-1]
        assert "(100% of" in last, part
    assert "V/V0 =" in de and "passes" in de
