#!/bin/bash
# Set up gelfem on a fresh Debian 12/13 machine (as root) and run the demo or the tests.
#   bash docker/install.sh demo    # install, then run the main demo into out/
#   bash docker/install.sh test    # install (with ParaView, pvpython and xvfb), then run the whole test suite
#   bash docker/install.sh none    # install only
#   bash docker/install.sh apt     # only the Debian packages (container layer)
#   bash docker/install.sh apt-test  # only the Debian packages, with the test suite's ParaView
# Idempotent: a second run skips what is already there.
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-none}"
say() { echo "[gelfem setup] $*"; }

APT_PKGS="python3-dolfinx-real python3-petsc4py python3-mpi4py python3-gmsh python3-meshio \
python3-h5py python3-venv python3-dev python3-scipy python3-matplotlib python3-tqdm libopenblas0-pthread \
openmpi-bin git ca-certificates python3-numba lammps libegl1 libegl-mesa0 libosmesa6"
# the GL libraries: pip's vtk (gelfem view) renders off-screen through EGL or OSMesa (no X)
# the tests also drive ParaView (pvpython under xvfb), the users' post-processor (~1 GB);
# xauth (for xvfb-run) and the Mesa drivers are only recommended, so named here
if [ "$what" = "test" ] || [ "$what" = "apt-test" ]; then APT_PKGS="$APT_PKGS paraview python3-paraview xvfb xauth libgl1-mesa-dri"; fi
missing=""
for p in $APT_PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
    say "apt-get install:$missing"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends $missing >/dev/null
else
    say "Debian packages present (dolfinx stack, OpenBLAS)"
fi

if [ "$what" = "apt" ] || [ "$what" = "apt-test" ]; then exit 0; fi

if [ ! -x .venv/bin/python ]; then
    say "creating .venv (with Debian's site packages)"
    /usr/bin/python3 -m venv --system-site-packages .venv
fi
if ! .venv/bin/python -c "import gelfem, pytest, pyvista" 2>/dev/null || [ ! -x .venv/bin/ruff ]; then
    say "pip install -e .[test] into .venv"
    .venv/bin/pip install -q --disable-pip-version-check -e ".[test]"
else
    say "gelfem already installed in .venv"
fi
.venv/bin/python -c "import dolfinx; print('[gelfem setup] dolfinx', dolfinx.__version__)"

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_tcp_if_include=lo
case "$what" in
    demo)
        say "running the main demo: gelfem compare demos/swelling.toml --out out/compare --quick"
        say "(every level on the paper's scene, ~2 min on 2 cores: out/compare/compare.csv, figure7.png)"
        .venv/bin/gelfem compare demos/swelling.toml --out out/compare --quick
        ;;
    test)
        # CI (CI=true) also runs the slow tests: the suite inside the other Debian release.
        # The heavy tests (tests/heavy.txt, ~50 min more on 2 cores) only with GELFEM_HEAVY=1,
        # so that a run with the container beside it stays under an hour.
        slow=""; [ -n "${CI:-}" ] && slow="--runslow"
        sel=(-m "not heavy"); [ -n "${GELFEM_HEAVY:-}" ] && sel=()
        say "running the test suite ${slow:+(with the slow cross-release container test)}" \
            "${GELFEM_HEAVY:+(with the heavy tests)}"
        .venv/bin/python -m pytest -q -ra --durations=40 $slow "${sel[@]}" tests
        ;;
    none) ;;
    *) echo "usage: bash docker/install.sh [demo|test|none|apt|apt-test]" >&2; exit 2 ;;
esac
