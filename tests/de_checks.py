"""Checks shared by the 2D and 3D discrete-element tests (not collected by pytest)."""

import math

import numpy as np
import pytest

from gelfem.de import model as dem
from gelfem.de.chemistry import conductance, nernst_planck_step
from gelfem.de.dynamics import Integrator, UnstableStep
from gelfem.de.lattice import dual_volumes


def slab_series(x, t, terms=400):
    """Slab 0 < x < 1, c = 1 at t = 0, c = 0 at x = 1, no flux at x = 0 (Fourier series)."""
    k = np.arange(terms)[:, None]
    lam = (2 * k + 1) * math.pi / 2
    return np.sum(4 * (-1) ** k / ((2 * k + 1) * math.pi) * np.cos(lam * x) * np.exp(-(lam**2) * t), axis=0)


def ambipolar(z, D) -> float:
    """Electroneutral diffusivity of one binary salt (no fixed charge), derived by hand:
    zero current and z+ c+ = -z- c- give D+ D- (z+ - z-) / (z+ D+ - z- D-)."""
    (zp, zm), (Dp, Dm) = z, D
    return Dp * Dm * (zp - zm) / (zp * Dp - zm * Dm)


def diffusion_errors(block, sizes, z=(1, -1), D=(1.0, 1.0)):
    """Max errors of the lattice Nernst-Planck step for a binary salt (formula units c = 1 at
    t = 0, 0 on x = 1) against ``slab_series`` at the ambipolar diffusivity, on the unit bars
    ``block(n)`` -> (x, cells), dt ~ h^2. Returns (h, errors, worst electroneutrality)."""
    stoich = (-z[1], z[0])
    Da = ambipolar(z, D)
    errs, hs, charge = [], [], 0.0
    for n in sizes:
        x, cells = block(n)
        x = x / n
        G = conductance(x, cells, 1.0)
        V = dual_volumes(x, cells, len(x))
        bnd = np.where(np.isclose(x[:, 0], 1.0))[0]
        c = np.outer(stoich, np.ones(len(x)))
        c[:, bnd] = 0.0
        zero = np.zeros(len(x))
        T = 0.1
        steps = int(round(T / (0.2 / n**2) * Da))
        for _ in range(steps):
            c, _ = nernst_planck_step(
                c * V, c, V, zero, G, z, D, T / steps, bnd, np.zeros((2, len(bnd))), np.zeros(len(bnd))
            )
        charge = max(charge, float(np.abs(np.asarray(z) @ c).max()))
        errs.append(np.abs(c[0] / stoich[0] - slab_series(x[:, 0], Da * T)).max())
        hs.append(1 / n)
    return np.array(hs), np.array(errs), charge


def diffusion_rate(block, sizes, z=(1, -1), D=(1.0, 1.0)) -> float:
    """Fitted rate of ``diffusion_errors``."""
    hs, errs, _ = diffusion_errors(block, sizes, z, D)
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def energy_and_blowup(m, lat, theta_noise: float = 0.0):
    """Energy drift < 1e-6 over 1e4 undamped steps at 0.05 dt_crit; the guard refuses a step
    above dt_crit; bypassing it, the motion blows up."""
    it = m.integrator
    fixes = (it.fix_x, it.fix_y, it.fix_theta, it.fix_z)
    rng = np.random.default_rng(3)
    integ = Integrator(m.beams, it.mass, it.inertia, 0.05 * it.dt_crit, it.dt_crit, 0.0, *fixes)
    st = dem.start_state(m)
    st.x += 1e-7 * rng.standard_normal(st.x.shape)
    st.theta += theta_noise * rng.standard_normal(st.theta.shape)
    for a, fix in enumerate((it.fix_x, it.fix_y, it.fix_z)):
        if fix is not None:
            st.x[fix, a] = lat.x0[fix, a]
    if it.fix_theta is not None:
        st.theta[it.fix_theta] = 0.0
    rest = lat.L0.copy()
    st = integ.start(st, rest)
    total = []
    for _ in range(10000):
        st = integ.step(st, rest)
        total.append(st.energy + integ.kinetic(st))
    total = np.array(total)
    assert abs(total[-1000:].mean() - total[:1000].mean()) / total[:1000].mean() < 1e-6
    with pytest.raises(UnstableStep, match="critical step"):
        Integrator(m.beams, it.mass, it.inertia, 1.05 * it.dt_crit, it.dt_crit)
    bad = Integrator(m.beams, it.mass, it.inertia, 1.3 * it.dt_crit, 10 * it.dt_crit, 0.0, *fixes)
    st2 = dem.start_state(m)
    st2.x += 1e-9 * rng.standard_normal(st2.x.shape)
    st2 = bad.start(st2, rest)
    e0 = st2.energy
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(400):
            st2 = bad.step(st2, rest)
    assert not np.isfinite(st2.energy) or st2.energy > 1e6 * e0


def patch_expansion(m, lat):
    """Uniform eigenstrain (rest lengths x 1.03): every position scales by 1.03 about the
    symmetry corner, no rotations, volume x 1.03^dim."""
    rest = lat.L0 * 1.03
    st = m.integrator.start(dem.start_state(m), rest)
    st, _ = m.integrator.relax(st, rest, 1e-14, 100000)
    assert np.allclose(st.x, 1.03 * lat.x0, rtol=0, atol=1e-9 * lat.x0.max())
    assert np.abs(st.theta).max() < 1e-9
    V = dual_volumes(st.x, lat.cells, lat.n)
    assert V.sum() / lat.volume0.sum() == pytest.approx(1.03**lat.dim, rel=1e-9)
