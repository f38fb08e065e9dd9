"""The whole suite inside a podman image of the other Debian release (dolfinx 0.5.2 <-> 0.9.0).
Slow (a container build): runs with --runslow, which CI sets (docker/install.sh test). Its
process starts with the session's first test (``conftest``: marker "background"), not at
collection, and runs beside the host's suite; the test, ordered last, waits for it."""

import os
import re
import signal
import subprocess
import tempfile

import pytest

from conftest import BACKGROUND, ROOT


def start_in_background():
    """(process, log file) of docker/cross_release.sh, output to the log (no pipe to fill)."""
    log = tempfile.NamedTemporaryFile("w+", prefix="gelfem-cross-release-", suffix=".log")
    cmd = ["bash", str(ROOT / "docker" / "cross_release.sh")]
    # its own process group: stopping it also stops the podman run it started (stop())
    proc = subprocess.Popen(
        cmd, stdout=log, stderr=subprocess.STDOUT, text=True, cwd=ROOT, start_new_session=True
    )
    return proc, log


def stop(proc, sig=signal.SIGTERM):
    """Stop the script and every process it started (its process group)."""
    if proc.poll() is None:
        os.killpg(proc.pid, sig)


@pytest.mark.slow
@pytest.mark.background
def test_suite_passes_in_the_other_debian_release(request):
    _, (proc, log) = BACKGROUND.get(request.node.nodeid) or (None, start_in_background())
    try:
        rc = proc.wait(timeout=3000)
    except subprocess.TimeoutExpired:
        stop(proc, signal.SIGKILL)
        raise
    log.seek(0)
    out = log.read()
    tail = out[-8000:]
    assert rc == 0, tail
    assert "dolfinx 0.9.0" in out or "dolfinx 0.5.2" in out
    summary = [ln for ln in out.splitlines() if " passed" in ln and " in " in ln]
    # "1 failed" or "1 error" in pytest's last summary line is not fine
    assert summary and not re.search(r"\b\d+ (failed|errors?)\b", summary[-1]), tail
