"""The container and licence files: docker/README.md's build and run commands (run where
podman exists; the build is slow), the scripts citing only files of the repository, and a
LICENSE that says what pyproject.toml says."""

import re
import shutil
import subprocess
import tomllib

import pytest

from conftest import ROOT

DOCKER = ROOT / "docker"


def _blocks(text: str) -> list[list[str]]:
    """The command lines of every ```bash block (comments cut off)."""
    found = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    return [[ln.split("  #")[0].strip() for ln in b.splitlines() if ln.strip()] for b in found]


def test_licence_file_is_the_one_pyproject_names():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    text = (ROOT / "LICENSE").read_text()
    assert meta["license"] == {"text": "MIT"}
    assert text.startswith("MIT License") and "Permission is hereby granted, free of charge" in text


def test_container_files_cite_only_files_of_the_repository():
    """Every repository path named in docker/ (scripts, Dockerfile, README) exists; the
    scripts name no file outside the repository (PLATFORM.md is not in it)."""
    named = set()
    for f in DOCKER.iterdir():
        if f.is_file():
            text = f.read_text()
            assert "PLATFORM.md" not in text, f.name
            named |= set(re.findall(r"(?<![\w/.])((?:docker|demos|tests|meshes|gelfem)/[\w./-]+\w)", text))
    assert "docker/base_image.sh" in named
    missing = sorted(p for p in named if not (ROOT / p).exists())
    assert not missing


def test_readme_documents_build_run_and_the_test_image():
    blocks = _blocks((DOCKER / "README.md").read_text())
    lines = [ln for b in blocks for ln in b]
    assert "bash docker/base_image.sh" in lines
    assert any(ln.startswith("podman build --pull=never -t gelfem ") for ln in lines)
    assert any("--build-arg TEST=yes" in ln for ln in lines)
    assert any(ln.startswith("podman run --rm gelfem ") for ln in lines)
    # the test image's apt layer has ParaView (install.sh apt-test), the plain one not
    dockerfile = (DOCKER / "Dockerfile").read_text()
    assert 'if [ "$TEST" = yes ]; then bash docker/install.sh apt-test' in dockerfile
    script = (DOCKER / "install.sh").read_text()
    assert re.search(r'"\$what" = "apt-test" \]; then APT_PKGS="\$APT_PKGS paraview', script)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("podman") is None, reason="podman is not installed")
def test_readme_build_and_run_commands_work(tmp_path):
    """The first block of docker/README.md as a user types it (the demo and the long run
    left out): base image, build, `gelfem --version` in the image, then a check of a demo."""
    block = _blocks((DOCKER / "README.md").read_text())[0]
    keep = [ln for ln in block if "demos/swelling.toml" not in ln and ln != "podman run --rm gelfem"]
    keep.append("podman run --rm gelfem gelfem check demos/fixed_domain_1d.toml")
    script = "set -euo pipefail\n" + "\n".join(keep) + "\n"
    p = subprocess.run(["bash", "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=3600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert re.search(r"^gelfem \d+\.\d+", p.stdout, flags=re.M), p.stdout[-2000:]
    assert "valid chemo-electric scene" in p.stdout
