"""The command line's output: the form compiler's build logs (FFCx/cffi on a fresh JIT
cache: "INFO:root:running build_ext", gcc lines) only with --verbose."""

import os
import subprocess
import sys

from conftest import ROOT

SCENE = """model = "chemo-electric"
[geometry]
dim = 1
bath = [0.015]
gel = [0.005]
symmetry = "half"
growth = 1.3
bulk_size = 2.5e-4
[time]
end = 1.0
[output]
png = false
xdmf = false
"""


def _run(tmp_path, name, *extra):
    f = tmp_path / "s.toml"
    f.write_text(SCENE)
    env = dict(os.environ, PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(tmp_path / f"cache_{name}"))
    p = subprocess.run(
        [sys.executable, "-m", "gelfem.cli", "run", str(f), "--out", str(tmp_path / name), *extra],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    return p.stdout + p.stderr


def test_compiler_logs_only_with_verbose(tmp_path):
    import dolfinx

    quiet = _run(tmp_path, "quiet")
    assert "gelfem: wrote" in quiet and "slab" in quiet
    assert "build_ext" not in quiet and "gcc" not in quiet
    # the cache was fresh: the forms were compiled, so there were build logs to hide
    assert any(f.suffix in (".so", ".c") for f in (tmp_path / "cache_quiet").rglob("*"))
    loud = _run(tmp_path, "loud", "--verbose")
    if dolfinx.__version__.startswith("0.5"):
        # dolfinx 0.5's JIT logs each build at INFO (0.9's logs nothing there by default)
        assert "build_ext" in loud
