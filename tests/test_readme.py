"""The README runs as written, and the docs point at what exists.

* Every command of the README's ```bash blocks runs (exit 0) in a scratch directory holding
  copies of demos/*.toml (shortened under CI=true where a command would take minutes), in the
  README's order; ``gelfem bench`` in a test of its own (heavy). The set-up and container
  commands are the ones CI and the cross-release test run: the test checks that they are.
* The ```python blocks run, and the ```toml scene passes ``gelfem check`` and runs.
* Every command ``gelfem --help`` lists has an example in the README.
* Every relative link (with its #anchor) and every repository path in backticks in README.md,
  demos/*.md and the demo scripts' markdown exists; the pages other helpers add
  (demos/scene-reference.md, tests/README.md, docker/README.md) may be missing here.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import subprocess
import tomllib
from pathlib import Path

import pytest

from conftest import PYTHON, ROOT, run_mpi, scene_toml

README = ROOT / "README.md"
TEXT = README.read_text()
CI = bool(os.environ.get("CI"))
CUT_1D = {"geometry.dim": 1, "geometry.bath": [0.015], "geometry.gel": [0.005], "geometry.symmetry": "half"}
# CI=true: shorter versions of the scenes whose README command takes minutes
SHORT = {"swelling.toml": CUT_1D}
# pages another helper adds; links to them may dangle on this branch until it is merged
ADDED_ELSEWHERE = {"demos/scene-reference.md", "tests/README.md", "docker/README.md", "LICENSE"}


def blocks(lang: str, text: str = TEXT) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.S | re.M)


def commands() -> list[str]:
    """The README's shell commands: continuation lines joined, comments dropped."""
    out = []
    for block in blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #")[0].strip()
            if line and not line.startswith("#"):
                out.append(" ".join(line.split()))
    return out


def _with(d: dict, dotted: dict) -> dict:
    for key, value in dotted.items():
        *heads, last = key.split(".")
        t = d
        for h in heads:
            t = t.setdefault(h, {})
        t[last] = value
    return d


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """A scratch directory like the repository's top: demos/ with the scenes (shortened
    under CI), meshes/ linked."""
    w = tmp_path_factory.mktemp("readme")
    (w / "demos").mkdir()
    for scene in (ROOT / "demos").glob("*.toml"):
        if CI and scene.name in SHORT:
            d = _with(tomllib.loads(scene.read_text()), SHORT[scene.name])
            (w / "demos" / scene.name).write_text(scene_toml(d))
        else:
            (w / "demos" / scene.name).write_text(scene.read_text())
    (w / "meshes").symlink_to(ROOT / "meshes")
    return w


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")


def run_command(cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    """One README command, with .venv/bin/gelfem as this interpreter's ``-m gelfem.cli``."""
    args = shlex.split(cmd)
    env_prefix = {}
    while args and re.fullmatch(r"[A-Z_]+=\S*", args[0]):
        k, _, v = args.pop(0).partition("=")
        env_prefix[k] = v
    assert env_prefix.keys() <= {"OMPI_ALLOW_RUN_AS_ROOT", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"}, cmd
    if args[:3] == ["mpirun", "-n", "2"] and args[3] == ".venv/bin/gelfem":
        return run_mpi(["-m", "gelfem.cli", *args[4:]], cwd=cwd, check=False)
    assert args[0] == ".venv/bin/gelfem", f"a README command that no test runs: {cmd}"
    return subprocess.run(
        [PYTHON, "-m", "gelfem.cli", *args[1:]],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=1800,
    )


def _runs_here(cmd: str) -> bool:
    return ".venv/bin/gelfem" in cmd and " bench " not in f" {cmd} "


def test_readme_commands_run(work):
    """Every gelfem command of the README (but bench, below), in order: exit 0, and what it
    says it writes is there."""
    cmds = [c for c in commands() if _runs_here(c)]
    assert len(cmds) >= 8
    for cmd in cmds:
        p = run_command(cmd, work)
        assert p.returncode == 0, f"{cmd}\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}"
        out = re.search(r"--out (\S+)", cmd)
        if out:
            assert (work / out.group(1)).exists(), cmd
    assert (work / "out/fd1/summary.json").is_file() and (work / "out/fd1-np2/summary.json").is_file()
    assert (work / "out/compare/compare.csv").is_file() and (work / "out/compare/figure7.png").is_file()


def test_readme_bench_command(work, tmp_path):
    """The README's ``gelfem bench`` example (a few minutes: every method, best of 3 runs)."""
    (cmd,) = [c for c in commands() if " bench " in f" {c} "]
    p = run_command(cmd, work)
    assert p.returncode == 0, f"{cmd}\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}"
    out = work / re.search(r"--out (\S+)", cmd).group(1)
    assert (out / "work_precision.csv").is_file() and (out / "work_precision.png").is_file()


def test_readme_setup_and_container_commands_are_what_ci_runs():
    """The quick start and the Docker lines: ``install.sh test`` is what CI runs (.ci/run);
    ``install.sh demo`` runs the README's compare command (run above); the podman lines are
    what docker/cross_release.sh runs (the slow cross-release test)."""
    others = [c for c in commands() if ".venv/bin/gelfem" not in c]
    assert "bash docker/install.sh demo" in others and "bash docker/install.sh test" in others
    install = (ROOT / "docker" / "install.sh").read_text()
    demo = re.search(r"^\s*demo\)\n(.*?);;", install, flags=re.S | re.M).group(1)
    (demo_cmd,) = [ln.strip() for ln in demo.splitlines() if ln.strip().startswith(".venv/bin/gelfem")]
    assert demo_cmd in commands()
    assert "bash docker/install.sh test" in (ROOT / ".ci" / "run").read_text().splitlines()
    cross = (ROOT / "docker" / "cross_release.sh").read_text()
    for c in others:
        if c.startswith("podman build"):
            assert "-f docker/Dockerfile" in c and c.endswith(" .") and "-f docker/Dockerfile ." in cross
        elif c.startswith("podman run"):
            assert "podman run --rm" in cross
        else:
            assert c.startswith("bash docker/install.sh "), f"a README command that no test runs: {c}"


def test_readme_python_blocks_run(work):
    code = blocks("python")
    assert code, "no ```python block in the README"
    for i, block in enumerate(code):
        f = work / f"readme_example{i}.py"
        f.write_text(block)
        p = subprocess.run([PYTHON, f], cwd=work, env=_env(), capture_output=True, text=True, timeout=900)
        assert p.returncode == 0, block + p.stderr[-3000:]


def test_readme_toml_example_passes_check_and_runs(work):
    toml = blocks("toml")
    assert toml, "no ```toml block in the README"
    for i, block in enumerate(toml):
        f = work / f"example{i}.toml"
        f.write_text(block)
        p = run_command(f".venv/bin/gelfem check {f.name}", work)
        assert p.returncode == 0 and "valid" in p.stdout, p.stderr
        p = run_command(f".venv/bin/gelfem run {f.name} --out out/example{i}", work)
        assert p.returncode == 0, p.stderr[-3000:]


def test_every_command_has_an_example():
    p = subprocess.run([PYTHON, "-m", "gelfem.cli", "--help"], env=_env(), capture_output=True, text=True)
    listed = re.findall(r"^    ([a-z][a-z-]+)", p.stdout.split("commands:")[1].split("examples:")[0], re.M)
    assert "run" in listed and "scene-reference" in listed, p.stdout
    shown = {c.split()[1] for c in commands() if c.startswith(".venv/bin/gelfem ")}
    missing = [c for c in listed if c not in shown]
    assert not missing, f"gelfem --help lists commands the README shows no example of: {missing}"


def test_readme_fits_on_a_few_pages():
    assert len(TEXT.splitlines()) <= 250


# --- links and paths ----------------------------------------------------------------------


def slug(heading: str) -> str:
    """GitHub's anchor of a heading."""
    s = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return s.replace(" ", "-")


def _prose(text: str) -> str:
    return re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)


def _markdown_of_script(path: Path) -> str:
    """The markdown cells of a jupytext percent script, as markdown."""
    out, inside = [], False
    for line in path.read_text().splitlines():
        if line.startswith("# %%"):
            inside = "[markdown]" in line
            continue
        if inside and line.startswith("#"):
            out.append(line[2:])
    return "\n".join(out)


def _anchors(md: Path) -> set[str]:
    return {slug(h) for h in re.findall(r"^#{1,6} (.+)$", _prose(md.read_text()), flags=re.M)}


PAGES = [README, *sorted((ROOT / "demos").glob("*.md"))]
SCRIPTS = sorted((ROOT / "demos").glob("demo_*.py"))


@pytest.mark.parametrize("page", PAGES + SCRIPTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_and_paths_exist(page):
    text = _markdown_of_script(page) if page.suffix == ".py" else page.read_text()
    prose = _prose(text)
    bad = []
    for target in re.findall(r"\]\(([^)\s]+)\)", prose):
        if re.match(r"[a-z]+:", target):
            continue  # http(s):, mailto:
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        rel = os.path.relpath(dest, ROOT)
        if not dest.exists():
            if rel not in ADDED_ELSEWHERE:
                bad.append(target)
            continue
        if anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(target)
    for path in re.findall(r"`((?:gelfem|demos|tests|docker|meshes|\.ci)/[\w./*-]*)`", text):
        if path.rstrip("/") not in ADDED_ELSEWHERE and not glob.glob(str(ROOT / path)):
            bad.append(path)
    assert not bad, f"{page.name}: links or paths that do not exist: {bad}"


def test_long_pages_have_contents():
    for page in PAGES:
        text = page.read_text()
        if len(text.splitlines()) > 100:
            assert re.search(r"^Contents", text, flags=re.M), f"{page.name}: no table of contents"
