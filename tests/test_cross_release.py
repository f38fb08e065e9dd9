"""The whole suite inside a podman image of the other Debian release (dolfinx 0.5.2 <-> 0.9.0).
Slow (a container build): runs with --runslow, which CI sets (docker/install.sh test)."""

import re
import subprocess

import pytest

from conftest import ROOT


@pytest.mark.slow
def test_suite_passes_in_the_other_debian_release():
    p = subprocess.run(
        ["bash", str(ROOT / "docker" / "cross_release.sh")],
        capture_output=True,
        text=True,
        timeout=3000,
        cwd=ROOT,
    )
    tail = p.stdout[-4000:] + p.stderr[-4000:]
    assert p.returncode == 0, tail
    assert "dolfinx 0.9.0" in p.stdout or "dolfinx 0.5.2" in p.stdout
    summary = [ln for ln in p.stdout.splitlines() if " passed" in ln and " in " in ln]
    # "2 xfailed" (strict, known defects) is fine; "1 failed" or "1 error" is not
    assert summary and not re.search(r"\b\d+ (failed|errors?)\b", summary[-1]), tail
