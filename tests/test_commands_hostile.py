"""Issue 14 for `gelfem bench`, `gelfem view` and `gelfem compare`: a bad --out (a file, under a
file, not creatable, empty), a bad scene, unknown --levels, unreadable run directories (a run
killed while writing its fields) end with exit 2 and one line; a signal ends bench and
compare with exit 143/130 and one line, never a traceback."""

import os
import signal
import subprocess
import time

import pytest

from conftest import PYTHON, ROOT
from hostile import cli, one_error_line

BENCH_1D = ROOT / "demos" / "bench_1d.toml"


@pytest.fixture
def afile(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    return f


@pytest.mark.parametrize("command", ["bench", "compare"])
def test_bad_out_directory(command, tmp_path, afile):
    cases = [
        ("", "empty string"),
        (afile, "is not a directory"),
        (afile / "sub", "is a file"),
        ("/proc/gelfem-out", "cannot be created"),
    ]
    for out, text in cases:
        rc, _, err = cli(command, BENCH_1D, "--out", out, "--quick")
        assert rc == 2 and text in one_error_line(err), (out, err)


@pytest.mark.parametrize("command", ["bench", "compare"])
def test_bad_scene(command, tmp_path, afile):
    bad = tmp_path / "bad.toml"
    bad.write_text(BENCH_1D.read_text().replace("salt = 1.0", "salt = -1.0"))
    cases = ((tmp_path / "none.toml", "does not exist"), (afile, "not valid TOML"), (bad, "bath.salt"))
    for scene, text in cases:
        rc, _, err = cli(command, scene, "--out", tmp_path / "o", "--quick")
        assert rc == 2 and text in one_error_line(err), (scene, err)


def test_compare_unknown_levels(tmp_path):
    for levels in ("foo,bar", "", " , ", "chemo-electric,foo"):
        rc, _, err = cli("compare", BENCH_1D, "--out", tmp_path / "o", "--levels", levels, "--quick")
        assert rc == 2 and "--levels" in one_error_line(err), (levels, err)


def test_view_bad_out_and_unreadable_runs(tmp_path, afile):
    run = tmp_path / "run"
    run.mkdir()
    (run / "fields.xdmf").write_text("")  # killed before its first write
    (run / "fields.h5").write_text("garbage")
    for out, text in (
        (afile / "v.png", "is a file"),
        (tmp_path, "is a directory"),
        (tmp_path / "v.jpg", "must end in .png"),
        ("", "empty string"),
    ):
        rc, _, err = cli("view", run, "--out", out)
        assert rc == 2 and text in one_error_line(err), (out, err)
    for name, text in (("fields.xdmf", ""), ("fields.pvd", "<VTKFile")):
        d = tmp_path / name
        d.mkdir()
        (d / name).write_text(text)
        rc, _, err = cli("view", d, "--out", tmp_path / "v.png")
        assert rc == 2 and "cannot be read" in one_error_line(err), err
    rc, _, err = cli("view", tmp_path / "none", "--out", tmp_path / "v.png")
    assert rc == 2 and "is not a directory" in one_error_line(err)


def _stopped(args, sig, wait_for: str, timeout=240):
    """Start `gelfem ARGS`, send ``sig`` when stdout shows ``wait_for``; (rc, stderr)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [PYTHON, "-m", "gelfem.cli", *map(str, args)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.time()
    for line in proc.stdout:
        if wait_for in line:
            break
        assert time.time() - t0 < timeout, "no progress"
    else:
        pytest.fail(f"ended before {wait_for!r}: {proc.communicate()}")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


@pytest.mark.parametrize(
    "command,sig,code,wait_for",
    [
        ("bench", signal.SIGTERM, 143, "reference"),
        ("compare", signal.SIGINT, 130, "gelfem compare: electroneutral"),
    ],
)
def test_signal_ends_bench_and_compare_cleanly(command, sig, code, wait_for, tmp_path):
    out = tmp_path / "o"
    rc, err = _stopped([command, BENCH_1D, "--out", out, "--quick"], sig, wait_for)
    assert rc == code, err[-2000:]
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("gelfem:")]
    name = signal.Signals(sig).name
    assert lines == [f"gelfem: {command} interrupted by {name}; the files written so far are in {out}"], err
    assert not (out / ".gelfem.lock").exists()
