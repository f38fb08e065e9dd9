"""Issue 14 for the levels with runners of their own: the gel-only levels (electroneutral,
porous-media), the staggered coupling and the discrete elements. A signal stops each at a
step boundary (status interrupted, exit 130/143, files readable); ``--resume`` (after the
signal or after kill -9) ends with the uninterrupted run's summary and history.

Runs are short 1D scenes (~800 slabs in ~3 s; the DE lattice 40 chemistry steps in ~4 s).
The references are the same scenes run without interruption in this module."""

import csv
import json
import os
import signal

import pytest

from conftest import run_cli
from hostile import BASE_1D, STATISTICAL, cli, one_error_line, replace
from test_runs_survive import _start, _wait_rows

EN_1D = """model = "electroneutral"
[geometry]
dim = 1
bath = [0.015]
gel = [0.005]
symmetry = "half"
bulk_size = 1.0e-4
[time]
end = 50.0
tolerance = 2e-3
dt_max = 0.1
max_slabs = 1000
[output]
png = false
every = 200
checkpoint_every = 100
"""
PM_1D = (
    replace(replace(EN_1D, '"electroneutral"', '"porous-media"'), "every = 200", "every = 50")
    + "[gel]\npermeability = 1e-12\n"
)
# staggered backward Euler below the charge-relaxation time (4e-10 s): 400 equal steps
STAGGERED_1D = BASE_1D
for _old, _new in (
    ("end = 3000.0", "end = 2.0e-7"),
    ("dt_initial = 1.0e-3", "dt_initial = 5e-10"),
    ("every = 5", "every = 100\ncheckpoint_every = 100\npng = false"),
    ("dt_max = 400.0", "dt_max = 400.0\nmax_slabs = 1000"),
):
    STAGGERED_1D = replace(STAGGERED_1D, _old, _new)
STAGGERED_1D += '[numerics]\ncoupling = "staggered"\n'
DE_2D = """model = "discrete-element"
[geometry]
dim = 2
bath = [0.015, 0.015]
gel = [0.005, 0.005]
symmetry = "quarter"
interface_size = 5.0e-4
bulk_size = 5.0e-4
cells = "quad"
[gel]
fixed_charge = 2.0
shear_modulus = 1.0e4
chi = 0.5
polymer_fraction = 0.02
poisson_ratio = 0.3
[bath]
salt_initial = 2.0
salt = 1.0
[time]
end = 1000.0
[discrete]
chem_steps = 40
damping = 0.9
dt_factor = 0.5
[output]
png = false
checkpoint_every = 10
"""
SCENES = {"electroneutral": EN_1D, "porous-media": PM_1D, "staggered": STAGGERED_1D, "de": DE_2D}
# (rows to wait for before the signal, rows before kill -9: past a periodic checkpoint)
WAIT = {"electroneutral": (150, 330), "porous-media": (150, 330), "staggered": (150, 250), "de": (15, 25)}
FIELDS = {"electroneutral": "fields.h5", "porous-media": "fields.h5", "staggered": "fields.h5", "de": None}


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def _rows(out):
    with open(out / "history.csv") as fh:
        return list(csv.reader(fh))


def _numbers(a, b, where=""):
    """(relative difference, key) of every number of summary a against b (nested)."""
    out = []
    if isinstance(a, dict):
        for k in a:
            if k not in ("wall_time", "timings", "memory_peak"):  # seconds and bytes, not results
                out += _numbers(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        for i, (x, y) in enumerate(zip(a, b)):
            out += _numbers(x, y, f"{where}[{i}]")
    elif isinstance(a, (int, float)) and not isinstance(a, bool):
        out.append((abs(a - b) / max(abs(a), 1e-300), where))
    return out


COUNTS = (".newton_iterations", ".linear_solves", ".mechanical_steps", ".coupling_iterations")


def _scene(tmp_path, level):
    f = tmp_path / f"{level}.toml"
    f.write_text(SCENES[level])
    return f


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    cache = {}

    def get(level):
        if level not in cache:
            d = tmp_path_factory.mktemp(f"ref_{level}")
            p = run_cli(["run", _scene(d, level), "--out", d / "out"], timeout=300)
            assert p.returncode == 0, p.stderr[-2000:]
            cache[level] = (_summary(d / "out"), _rows(d / "out"))
        return cache[level]

    return get


def _fields_readable(out, level):
    if level == "de":  # the DE fields are written at the end of a complete run only
        return
    import h5py

    with h5py.File(out / FIELDS[level], "r") as h5:
        assert len(h5["Function"].keys()) > 0
    assert (out / "fields.xdmf").stat().st_size > 0


@pytest.mark.parametrize(
    "level,sig,code",
    [
        ("electroneutral", signal.SIGTERM, 143),
        ("porous-media", signal.SIGTERM, 143),
        ("staggered", signal.SIGTERM, 143),
        ("de", signal.SIGTERM, 143),
        ("de", signal.SIGINT, 130),
    ],
)
def test_signal_stops_at_a_step_and_resume_finishes(level, sig, code, tmp_path, references):
    f = _scene(tmp_path, level)
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, WAIT[level][0], proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err[-2000:]
    assert "Traceback" not in err
    s = _summary(out)
    lines = [ln for ln in err.splitlines() if ln.startswith("gelfem:")]
    assert lines == [
        f"gelfem: interrupted at t = {s['final_time']:.6g} s; resume with gelfem run {f} --out {out} --resume"
    ], err[-2000:]
    assert s["status"] == "interrupted" and 0 < s["final_time"] < 1000.0
    assert len(_rows(out)) == s["steps"] + 2  # header, t = 0, one per step
    assert (out / "checkpoint.npz").is_file() and not (out / ".gelfem.lock").exists()
    _fields_readable(out, level)
    p = run_cli(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.count("resuming from") == 1
    ref, ref_rows = references(level)
    done = _summary(out)
    assert done["status"] == "complete" and not (out / "checkpoint.npz").exists()
    # resumed with a fresh Jacobian where the uninterrupted run (modified Newton) reused one:
    # the same steps, values equal to the Newton tolerance (measured 7e-10 relative, the
    # porous medium; the staggered scheme and the DE lattice repeat the run exactly)
    worst = max((d for d in _numbers(ref, done) if d[1] not in COUNTS), default=(0, ""))
    assert worst[0] < (1e-12 if level in ("staggered", "de") else 1e-8), worst
    rows = _rows(out)
    assert [r[0] for r in rows] == [r[0] for r in ref_rows]  # no duplicated or missing rows
    if level == "porous-media":  # the resumed series beside the first
        assert (out / f"fields_from_{s['steps']}.pvd").is_file() and (out / "fields.pvd").is_file()


@pytest.mark.parametrize("level", ["electroneutral", "staggered", "de"])
def test_kill_then_resume_equals_uninterrupted_run(level, tmp_path, references):
    """kill -9 after a periodic checkpoint: the resumed run repeats the uninterrupted one
    (1e-10; the same Newton/mechanical step counts), the history row for row."""
    f = _scene(tmp_path, level)
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, WAIT[level][1], proc)
    proc.kill()
    proc.communicate(timeout=60)
    _fields_readable(out, level)
    p = run_cli(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "resuming from" in p.stdout
    ref, ref_rows = references(level)
    worst = max(_numbers(ref, _summary(out)))
    assert worst[0] < 1e-10, worst
    rows = _rows(out)
    assert len(rows) == len(ref_rows)
    for a, b in zip(rows[1:], ref_rows[1:]):
        assert [float(v) for v in a] == pytest.approx([float(v) for v in b], rel=1e-10, abs=1e-300)


def test_resume_refused_where_nothing_resumes(tmp_path):
    """The statistical theory has no steps: --resume names the level (exit 2); a checkpoint
    of another level is refused naming the key that differs."""
    f = tmp_path / "s.toml"
    f.write_text(STATISTICAL)
    out = tmp_path / "o"
    out.mkdir()
    rc, _, err = cli("run", f, "--out", out, "--resume")
    assert rc == 2 and "the statistical model writes no checkpoints" in one_error_line(err)
    # a DE checkpoint offered to the electroneutral level
    de, en = _scene(tmp_path, "de"), _scene(tmp_path, "electroneutral")
    proc = _start(["run", de, "--out", out])
    _wait_rows(out, 15, proc)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    rc, _, err = cli("run", en, "--out", out, "--resume")
    assert rc == 2 and "differs from the checkpoint's scene" in one_error_line(err)


@pytest.mark.mpi
@pytest.mark.parametrize("level", ["de", "electroneutral"])
def test_signal_and_resume_under_mpirun(level, tmp_path, references):
    """Under mpirun -n 2: SIGTERM to one rank stops both (the DE level computes on rank 0, the
    others wait; its interrupted summary used to hang rank 0 in a collective PETSc start when
    it alone imported dolfinx for the version stamp); --resume on 2 ranks ends with the
    uninterrupted serial run's summary."""
    from test_runs_survive import _mpirun, _mpirun_start, _ranks

    f = _scene(tmp_path, level)
    out = tmp_path / "o"
    proc = _mpirun_start(["run", f, "--out", out])
    _wait_rows(out, WAIT[level][0], proc)
    os.kill(_ranks(proc)[0], signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-3000:]
    assert "Traceback" not in err
    assert len([ln for ln in err.splitlines() if ln.startswith("gelfem: interrupted at t = ")]) == 1, err
    s = _summary(out)
    assert s["status"] == "interrupted" and len(_rows(out)) == s["steps"] + 2
    p = _mpirun(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    ref, ref_rows = references(level)
    worst = max((d for d in _numbers(ref, _summary(out)) if d[1] not in COUNTS), default=(0, ""))
    assert worst[0] < (1e-12 if level == "de" else 1e-8), worst
    assert [r[0] for r in _rows(out)] == [r[0] for r in ref_rows]
