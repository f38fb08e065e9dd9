"""The compiled (Numba) discrete-element kernels against the numpy ones, the reference: the
same forces, moments and energy and the same velocity-Verlet step to 1e-12, 2D and 3D, for
Euler-Bernoulli and Timoshenko beams and for the truss mode; the kernel choice; the truss
mode against its energy and against LAMMPS's harmonic bonds (an independent code, when
installed). Speed is in demos/benchmark_de.py, not here."""

import json
import math

import numpy as np
import pytest

from conftest import ROOT, run_cli
from gelfem.de import kernels, lammps
from gelfem.de.calibrate import beam_set, calibrate, regular_block
from gelfem.de.dynamics import Integrator, State, critical_step, forces
from gelfem.de.lattice import beam_share
from gelfem.de.truss import TrussSet, truss_forces, truss_of, truss_stiffness
from gelfem.scene import SceneError

needs_numba = pytest.mark.skipif(not kernels.numba_available(), reason="Numba is not installed")
TOL = 1e-12


def lattice(dim, n, timoshenko=False):
    x, cells, beams, diag = regular_block(*([n] * dim))
    x = x * 1e-4
    alpha, gamma = calibrate(2.4e4, 0.3, dim, timoshenko)
    share = beam_share(cells, beams) if dim == 3 else None
    return x, beam_set(x, beams, diag, 2.4e4, alpha, gamma, 0.3, timoshenko, share)


def disturbed(dim, x, b, seed=0, big=False):
    """Positions, rotations and rest lengths off equilibrium; ``big``: a few chords turned by
    up to a half turn (the kernel's atan2 branch outside its small-angle cone)."""
    rng = np.random.default_rng(seed)
    h = 1e-4
    x = x + 0.05 * h * rng.standard_normal(x.shape)
    if big:
        k = rng.choice(len(x), 5, replace=False)
        x[k] += h * rng.uniform(-1.5, 1.5, (5, dim))
    theta = 0.05 * rng.standard_normal((len(x),) if dim == 2 else (len(x), 3))
    rest = np.linalg.norm(b.d0, axis=1) * (1.0 + 0.02 * rng.random(len(b.i)))
    return x, theta, rest


def close(a, b, tol=TOL):
    """max |a - b| at most tol times the largest |b| (the scale of the array)."""
    return float(np.abs(a - b).max()) <= tol * float(np.abs(b).max())


@needs_numba
@pytest.mark.parametrize(
    "dim,timoshenko,big", [(2, False, False), (2, True, True), (3, False, False), (3, True, True)]
)
def test_compiled_forces_are_the_numpy_forces(dim, timoshenko, big):
    x0, b = lattice(dim, 6 if dim == 2 else 3, timoshenko)
    x, theta, rest = disturbed(dim, x0, b, big=big)
    Fn, Mn, En = forces(b, x, theta, rest, "numpy")
    Fc, Mc, Ec = forces(b, x, theta, rest, "numba")
    assert Fc.shape == Fn.shape and Mc.shape == Mn.shape
    assert close(Fc, Fn) and close(Mc, Mn) and abs(Ec - En) <= TOL * abs(En)
    t = truss_of(b)
    Ft, _, Et = forces(t, x, theta, rest, "numba")
    Fr, Mr, Er = forces(t, x, theta, rest, "numpy")
    assert Mr is None and close(Ft, Fr) and abs(Et - Er) <= TOL * abs(Er)


@needs_numba
def test_compiled_atan2_is_libm_in_every_quadrant():
    rng = np.random.default_rng(1)
    y, x = rng.standard_normal((2, 20000)) * 10.0 ** rng.uniform(-8, 3, (2, 20000))
    small = rng.uniform(-0.66, 0.66, 20000)  # the polynomial's cone |y| <= 0.66 x
    y = np.r_[y, small, 0.0, -0.0, 1.0]
    x = np.r_[x, np.ones(20000), 1.0, -1.0, 0.0]
    fast = kernels.compiled().atan2
    got = np.array([fast(a, c) for a, c in zip(y, x)])
    ref = np.array([math.atan2(a, c) for a, c in zip(y, x)])
    nz = ref != 0.0
    assert np.all(got[~nz] == ref[~nz])
    assert np.max(np.abs(got[nz] - ref[nz]) / np.abs(ref[nz])) <= 1e-15  # 1 ulp reached


def _integrator(b, x, kernel, damping, fixes, dtc=None):
    """Masses varying over the particles; the step given or computed."""
    mass = np.linspace(1.0, 2.0, len(x)) * 1e-5
    inertia = mass * 1e-8 / 6
    dtc = dtc or critical_step(b, x, mass, inertia)
    return Integrator(b, mass, inertia, 0.5 * dtc, dtc, damping, *fixes, kernel=kernel)


@needs_numba
@pytest.mark.parametrize(
    "dim,damping,truss",
    [(2, 0.0, False), (2, 3e4, False), (3, 0.0, False), (3, 3e4, False), (2, 3e4, True), (3, 0.0, True)],
)
def test_compiled_verlet_step_is_the_numpy_step(dim, damping, truss):
    x0, b = lattice(dim, 6 if dim == 2 else 3)
    x, theta, rest = disturbed(dim, x0, b, seed=2)
    if truss:
        b = truss_of(b)
    side = np.flatnonzero(x0[:, 0] == 0.0)
    fixes = (side, side[::2], side, side[::3] if dim == 3 else None)  # x, y, theta, z
    rng = np.random.default_rng(4)
    v = 1e-3 * rng.standard_normal(x.shape)
    w = 1e1 * rng.standard_normal(theta.shape)
    states, dtc = {}, None
    for kernel in ("numpy", "numba"):
        it = _integrator(b, x0, kernel, damping, fixes, dtc)
        dtc = it.dt_crit
        assert it.kernel == kernel
        st = it.start(State(x.copy(), theta.copy(), v.copy(), w.copy()), rest)
        states[kernel] = it.step(st, rest)
    n, c = states["numpy"], states["numba"]
    assert close(c.x - x, n.x - x) and close(c.v, n.v) and close(c.F, n.F)
    assert abs(c.energy - n.energy) <= TOL * abs(n.energy)
    if truss:
        assert np.array_equal(c.theta, theta) and n.M is None and c.M is None
    else:
        assert close(c.theta - theta, n.theta - theta) and close(c.w, n.w) and close(c.M, n.M)
    # the constraints hold: fixed components keep their velocity's decay only
    assert np.allclose(c.v[side, 0], v[side, 0] * math.exp(-damping * it.dt), rtol=1e-14, atol=0)


@pytest.mark.parametrize("dim", [2, 3])
def test_critical_step_is_the_same_on_every_call(dim):
    """ARPACK starts from a random vector unless given one: the critical step (and so a DE
    run) differed in its last bit between calls in one process (found by fuzzing the API)."""
    x, b = lattice(dim, 5)
    mass = np.linspace(1.0, 2.0, len(x)) * 1e-5
    steps = {critical_step(b, x, mass, mass * 1e-8 / 6) for _ in range(8)}
    assert len(steps) == 1 and np.isfinite(steps.pop())


def test_kernel_choice_env_and_fallback(monkeypatch):
    monkeypatch.setenv(kernels.ENV, "numpy")
    assert kernels.choose() == "numpy"
    x0, b = lattice(2, 3)
    assert _integrator(b, x0, None, 0.0, (None,) * 4).kernel == "numpy"
    monkeypatch.setenv(kernels.ENV, "fortran")
    with pytest.raises(SceneError, match=kernels.ENV):
        kernels.choose()
    monkeypatch.delenv(kernels.ENV)
    monkeypatch.setattr(kernels, "numba_available", lambda: False)
    assert kernels.choose() == "numpy" and kernels.choose("auto") == "numpy"
    with pytest.raises(SceneError, match="numba"):
        kernels.choose("numba")


@pytest.mark.parametrize("dim", [2, 3])
def test_truss_forces_are_minus_the_energy_gradient(dim):
    x0, b = lattice(dim, 3)
    t = truss_of(b)
    x, _, rest = disturbed(dim, x0, b, seed=5)
    F, E = truss_forces(t, x, rest)

    def energy(y):
        """independent energy: sum of k_a/2 (l - L)^2 over the springs"""
        return 0.5 * np.sum(t.ka * (np.linalg.norm(y[t.j] - y[t.i], axis=1) - rest) ** 2)

    h = 1e-9
    rng = np.random.default_rng(6)
    for p, a in zip(rng.choice(len(x), 6, replace=False), rng.integers(0, dim, 6)):
        xp, xm = x.copy(), x.copy()
        xp[p, a] += h
        xm[p, a] -= h
        assert abs(E - energy(x)) <= 1e-13 * E
        dE = (energy(xp) - energy(xm)) / (2 * h)
        assert abs(F[p, a] + dE) <= 1e-6 * np.abs(F).max()
    # the truss stiffness is minus the derivative of its forces at the stress-free state
    rest0 = np.linalg.norm(b.d0, axis=1)
    K = truss_stiffness(t, x0).toarray()
    u = 1e-9 * rng.standard_normal(x0.shape)
    dF = truss_forces(t, x0 + u, rest0)[0] - truss_forces(t, x0 - u, rest0)[0]
    assert np.allclose(-0.5 * dF.ravel(), K @ u.ravel(), rtol=0, atol=1e-6 * np.abs(K @ u.ravel()).max())


@pytest.mark.skipif(lammps.binary() is None, reason="LAMMPS (Debian package lammps) is not installed")
@pytest.mark.parametrize("dim,n", [(2, 8), (3, 4)])
def test_truss_mode_is_lammps_harmonic_bonds(dim, n, tmp_path):
    """Same lattice, same springs (K = k_a/2), same step: LAMMPS's NVE velocity Verlet and
    gelfem's truss mode (numpy, and compiled where Numba is) give the same motion."""
    x, b = lattice(dim, n)
    t = truss_of(b)
    kind, ka, rest_t = lammps.bond_types(t.ka, np.linalg.norm(b.d0, axis=1) * 1.01)
    t, rest = TrussSet(t.i, t.j, ka[kind], t.n_particles, dim), rest_t[kind]
    mass = np.full(len(x), 1e-5)
    dtc = critical_step(t, x, mass, mass)
    steps = 300
    ref = lammps.run(t, x, 1e-5, rest, 0.5 * dtc, steps, tmp_path)
    for kernel in ("numpy",) + (("numba",) if kernels.numba_available() else ()):
        it = Integrator(t, mass, mass, 0.5 * dtc, dtc, 0.0, kernel=kernel)
        st = it.start(State(x.copy(), np.zeros(0), np.zeros_like(x), np.zeros(0)), rest)
        for _ in range(steps):
            st = it.step(st, rest)
        u = np.abs(st.x - x).max()
        assert u > 1e-3 * 1e-4  # it moved (1 % rest-length mismatch: ~1e-6 m)
        assert np.abs(st.x - ref["x"]).max() <= 3e-12 * u
        assert abs(st.energy - ref["pe"]) <= 1e-12 * ref["pe"]


@needs_numba
def test_fiber_demo_same_with_either_kernel(tmp_path, monkeypatch):
    """The whole discrete-element run (chemistry, damped relaxation to steady state) gives
    the same summary with the compiled and with the numpy kernel."""
    summaries = {}
    for kernel in ("numpy", "numba"):
        monkeypatch.setenv(kernels.ENV, kernel)
        p = run_cli(["run", ROOT / "demos" / "fiber.toml", "--out", tmp_path / kernel])
        assert p.returncode == 0, p.stderr[-3000:]
        summaries[kernel] = json.loads((tmp_path / kernel / "summary.json").read_text())
    n, c = summaries["numpy"], summaries["numba"]
    assert n["force_kernel"] == "numpy" and c["force_kernel"] == "numba"
    assert c["mechanical_steps"] == n["mechanical_steps"]
    assert c["swelling_ratio"] == pytest.approx(n["swelling_ratio"], rel=1e-10, abs=0)
    assert c["gel_center"]["Cl"] == pytest.approx(n["gel_center"]["Cl"], rel=1e-10, abs=0)


def test_unknown_kernel_is_exit_2_naming_the_variable(tmp_path, monkeypatch):
    monkeypatch.setenv(kernels.ENV, "fortran")
    p = run_cli(["run", ROOT / "demos" / "fiber.toml", "--out", tmp_path])
    assert p.returncode == 2
    last = p.stderr.strip().splitlines()[-1]
    assert kernels.ENV in last and "allowed" in last


def test_without_numba_the_numpy_path_runs():
    """A machine without Numba (its import fails) runs the numpy kernels, and one step moves."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from gelfem.de import kernels\n"
        "from gelfem.de.calibrate import beam_set, calibrate, regular_block\n"
        "from gelfem.de.dynamics import Integrator, State\n"
        "x, cells, beams, diag = regular_block(3, 3)\n"
        "b = beam_set(x, beams, diag, 1.0, *calibrate(1.0, 0.3, 2))\n"
        "it = Integrator(b, np.ones(len(x)), np.ones(len(x)), 0.1, 0.2)\n"
        "rest = 1.01 * np.linalg.norm(b.d0, axis=1)\n"
        "st = it.start(State(x.copy(), np.zeros(len(x)), np.zeros_like(x), np.zeros(len(x))), rest)\n"
        "st = it.step(st, rest)\n"
        "print(kernels.numba_available(), it.kernel, float(np.abs(st.x - x).max()) > 0)\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False, cwd=ROOT
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split() == ["False", "numpy", "True"]
