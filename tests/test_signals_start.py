"""Issue 38 item 7 and issue 37 item 3: SIGINT or SIGTERM at any moment, start-up included
(while mpi4py imports, while dolfinx loads), ends the command with exit 130/143 and at most
one line, never a KeyboardInterrupt traceback; Ctrl-C at a terminal is acknowledged at once
("stopping at the end of this slab (t = ...); Ctrl-C again to abort"), a second one stops
at once (exit 130, or 143 when it is a SIGTERM)."""

from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import time

import pytest

from conftest import PYTHON, ROOT
from test_runs_survive import LONG_1D, _wait_rows


def _start(args, stderr=subprocess.PIPE):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [PYTHON, "-m", "gelfem.cli", *map(str, args)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=stderr,
        text=True,
    )


def _wait_for_library(proc, name: str, timeout: float = 120.0) -> bool:
    """Until the process has mapped a shared library named ``name`` (True), or has ended."""
    t0 = time.time()
    while time.time() - t0 < timeout and proc.poll() is None:
        try:
            if name in open(f"/proc/{proc.pid}/maps").read():
                return True
        except OSError:
            return False
        time.sleep(0.002)
    return False


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("moment", ["libmpi", "libdolfinx"])
def test_a_signal_during_start_up_exits_with_one_line(moment, sig, code, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(LONG_1D)
    proc = _start(["run", f, "--out", tmp_path / "o"])
    if not _wait_for_library(proc, moment):
        pytest.skip(f"the process ended before it loaded {moment}")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == code, err[-2000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err[-2000:]
    assert len([ln for ln in err.splitlines() if ln.strip()]) <= 1, err


def _read_until(fd, proc, text: str, timeout: float = 120.0) -> str:
    seen, t0 = "", time.time()
    while text not in seen and time.time() - t0 < timeout:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                seen += os.read(fd, 4096).decode(errors="replace")
            except OSError:
                break
        elif proc.poll() is not None:
            break
    return seen


def _run_at_a_terminal(tmp_path):
    """A long 1D run with its stderr on a pseudo-terminal, 30 history rows in: (proc, master, out)."""
    f = tmp_path / "s.toml"
    f.write_text(LONG_1D)
    out = tmp_path / "o"
    master, slave = pty.openpty()
    proc = _start(["run", f, "--out", out], stderr=slave)
    os.close(slave)
    _wait_rows(out, 30, proc)
    return proc, master, out


def test_ctrl_c_at_a_terminal_is_acknowledged_at_once(tmp_path):
    proc, master, out = _run_at_a_terminal(tmp_path)
    try:
        t0 = time.time()
        proc.send_signal(signal.SIGINT)
        seen = _read_until(master, proc, "Ctrl-C again to abort")
        assert "gelfem: stopping at the end of this slab (t = " in seen, seen
        assert time.time() - t0 < 30
        proc.wait(timeout=300)
        seen += _read_until(master, proc, "\n", timeout=2)
    finally:
        os.close(master)
    assert proc.returncode == 130, seen
    assert "Traceback" not in seen
    assert "gelfem: interrupted at t = " in seen and (out / "checkpoint.npz").is_file()


def test_a_second_signal_during_the_slab_stops_at_once(tmp_path):
    """Two signals reach the handlers one after the other while the slab runs: the process is
    stopped while both are sent (two SIGINTs would merge into one pending signal, so the
    second is a SIGTERM) and continued; the first asks for the end of the slab, the second
    stops at once with its own status (143)."""
    proc, master, out = _run_at_a_terminal(tmp_path)
    try:
        proc.send_signal(signal.SIGSTOP)
        proc.send_signal(signal.SIGINT)
        proc.send_signal(signal.SIGTERM)
        proc.send_signal(signal.SIGCONT)
        proc.wait(timeout=300)
        seen = _read_until(master, proc, "stopped at once", timeout=5)
    finally:
        os.close(master)
    assert proc.returncode == 143, seen
    assert "Traceback" not in seen
    assert "Ctrl-C again to abort" in seen and "stopped at once" in seen, seen


def test_ctrl_c_held_down_ends_with_130_and_no_traceback(tmp_path):
    """SIGINT every 5 ms from the run's middle until it has ended, the window of its exit
    (MPI finalising, Python resetting its handlers) included: exit 130, no traceback."""
    proc, master, _ = _run_at_a_terminal(tmp_path)
    seen, t0 = "", time.time()
    try:
        while proc.poll() is None and time.time() - t0 < 120:
            try:
                proc.send_signal(signal.SIGINT)
            except ProcessLookupError:
                break
            seen += _read_until(master, proc, "\0", timeout=0.005)
        proc.wait(timeout=300)
        seen += _read_until(master, proc, "\0", timeout=1)
    finally:
        os.close(master)
    assert proc.returncode == 130, seen
    assert "Traceback" not in seen and "KeyboardInterrupt" not in seen, seen
    assert seen.lstrip().startswith("gelfem: stopping at the end of this slab"), seen
