"""Swelling kinetics of curved gels on the porous-media level against their linear
poroelastic series: a sphere with its ions coupled and fast (in Donnan equilibrium as the
network moves: Tanaka-Fillmore with M_eff = M + the Donnan modulus) and a long cylinder
(a free disk in plane strain, its series derived here). The moduli M and G of the
prestretched gel come from closed_forms' energy, the series from scipy's roots and
quadrature, nothing from gelfem."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import j0, j1

import closed_forms as ref
from gelfem import scene as scn

D = 0.005  # gel diameter (m)
K_PERM = 1e-14  # permeability (m^4 / (N s))


def cylinder_series(G_over_M: float, alpha_max: float = 400.0):
    """(alpha_n, A_n) of a long free cylinder's area history (plane strain, drained rim),
    remaining fraction R(T) = sum A_n exp(-alpha_n^2 T), T = D t / a^2, D = k M.

    For a radial displacement curl u = 0, so div sigma' = grad p reads M grad e = grad p
    (e = div u); Darcy and incompressible constituents give e_t = k lap p, hence
    u_t = D grad(div u). Write u = u_inf + v, u_inf = eps r the final uniform strain and
    v(r, 0) = -eps r (no volume change at t = 0+). The rim is drained and free:
    sigma'_rr(v) = M v' + (M - 2G) v / r = 0 at r = a. v = J1(alpha r / a) exp(-alpha^2 T)
    solves the equation (grad div of J1 is -(alpha/a)^2 J1) and the rim condition when
    alpha J0(alpha) = 2 (G/M) J1(alpha) (J1' = J0 - J1 / x). These are the eigenfunctions of
    a Bessel Sturm-Liouville problem with weight r, so the projection of -eps r gives
    v(a, t) / v(a, 0) = sum b_n J1(alpha_n) exp(-alpha_n^2 T),
    b_n = int_0^1 s^2 J1(alpha_n s) ds / int_0^1 s J1(alpha_n s)^2 ds; the area change is
    2 pi a u(a), so this is the area's remaining fraction."""
    g = G_over_M

    def h(x):
        return x * j0(x) - 2 * g * j1(x)

    x = np.linspace(1e-3, alpha_max, int(1000 * alpha_max))
    hx = h(x)
    al = np.array([brentq(h, a, b, xtol=1e-14) for a, b, fa, fb in zip(x, x[1:], hx, hx[1:]) if fa * fb < 0])
    num = [quad(lambda s, a=a: s**2 * j1(a * s), 0, 1, limit=400)[0] for a in al]
    den = [quad(lambda s, a=a: s * j1(a * s) ** 2, 0, 1, limit=400)[0] for a in al]
    return al, np.array(num) / np.array(den) * j1(al)


def series_at(alpha, A, T) -> np.ndarray:
    return np.array([float(np.sum(A * np.exp(-(alpha**2) * t))) for t in np.atleast_1d(T)])


def test_cylinder_series_limits():
    """The series derived above: complete at T = 0 (the tail beyond alpha = 400 holds
    ~1.5e-3 of the change at the rim, where a Fourier-Bessel series converges slowest) and,
    for G = 0 (alpha_n the zeros of J0), Crank's cylinder series 4 sum exp(-alpha^2 T) /
    alpha^2 (The Mathematics of Diffusion, ch. 5)."""
    al, A = cylinder_series(0.5)
    assert series_at(al, A, 0.0)[0] == pytest.approx(1.0, abs=3e-3)  # measured 1.5e-3 short
    assert np.all(np.diff(series_at(al, A, [0.0, 0.01, 0.1, 1.0])) < 0)
    al0, A0 = cylinder_series(0.0, alpha_max=100.0)
    assert al0[:3] == pytest.approx([2.404825557695773, 5.520078110286311, 8.653727912911013], rel=1e-12)
    for T in (0.01, 0.1, 0.5):
        crank = float(np.sum(4 * np.exp(-(al0**2) * T) / al0**2))
        assert series_at(al0, A0, T)[0] == pytest.approx(crank, rel=1e-9)


def porous_scene(dim, shape, mesh, bath, mechanics=None, species=None):
    bulk, h0, growth = mesh
    d = {
        "model": "porous-media",
        "geometry": {
            "dim": dim,
            "shape": shape,
            "gel": [D],
            "bath": [0.015] * dim,
            "symmetry": "eighth" if dim == 3 else "quarter",
            "bulk_size": bulk,
            "interface_size": h0,
            "growth": growth,
        },
        "gel": {"permeability": K_PERM},
        "bath": {"salt_initial": 2.0, "salt": bath},
        "mechanics": mechanics or {},
        "time": {"scheme": "dG1"},
        "output": {"xdmf": False, "png": False},
    }
    if species:
        d["species"] = species
    return scn.parse(d)


def volume_history(s, salt_new: float, t_end: float, dt0: float, dt_max: float):
    """(t, V/V0) of the marched run from the reference state in the 2 mM bath."""
    from mpi4py import MPI

    from gelfem.fem import problem as ce
    from gelfem.fem.blocks.network import gel_forms
    from gelfem.fem.mesh import load_mesh
    from gelfem.fem.output import probes
    from gelfem.fem.stepping.march import march

    p = ce.build(s, load_mesh(s))
    ce.donnan_guess(p, 2.0)
    ce.exchange_bath(p, 2.0, salt_new)
    f = gel_forms(p, p.measures().dx)
    V0 = probes.integrate(f["volume0"], MPI.COMM_WORLD)
    slabs = march(p, t_end, dt0, dt_max, 1e-3, 2000)
    return np.array([(st.t, probes.integrate(f["volume"], MPI.COMM_WORLD) / V0) for st in slabs]).T


def test_sphere_with_coupled_ions_follows_tanaka_fillmore_with_the_donnan_modulus():
    """A 3D eighth sphere on the porous-media level, its ions coupled and fast (D = 1e-3
    m^2/s: a^2/D = 6 ms against tau ~ 3e3 s, so they stay in Donnan equilibrium with the bath
    as the network moves), the bath stepped by -0.1 % (2 -> 1.998 mM). The osmotic pressure
    of the Donnan ions depends on the volume only, so the Donnan modulus RT c_A^2 /
    sqrt(c_A^2 + 4 c_s^2) adds to the bulk modulus (G unchanged): the remaining fraction of
    the volume change follows Tanaka-Fillmore's full series (closed_forms) with
    M_eff = M + that modulus and D = k M_eff, within 1 % over t/tau = 0.01 .. 3 (the change:
    the statistical Q of the final bath, closed_forms). Measured 0.0059 of the change (dolfinx 0.5.2);
    with M alone the series misses by 11 %."""
    c1 = 1.998
    s = porous_scene(3, "sphere", (6.25e-4, 2.5e-4, 1.6), c1, species=ref.species("NaCl", D=1e-3))
    l0 = ref.prestretch(ref.donnan_1to1(2.0, 2.0)["pressure"])
    M, G = ref.moduli(l0)
    M_eff = M + ref.donnan_modulus(c1, 2.0)
    a, Dc = D / 2, K_PERM * M_eff
    tau = a**2 / (math.pi**2 * Dc)
    Q, _ = ref.swelling("NaCl", 2.0, c1, 2.0, dim=3)  # the stress balance of the final bath
    t, q = volume_history(s, c1, 3.5 * tau, 1e-4 * tau, 0.1 * tau)
    remaining = 1 - (q - 1) / (Q - 1)
    window = (t / tau >= 0.01) & (t / tau <= 3)
    err = np.abs(remaining - ref.tanaka_fillmore_remaining(Dc * t / a**2, G / M_eff))[window]
    alone = np.abs(remaining - ref.tanaka_fillmore_remaining(K_PERM * M * t / a**2, G / M))[window]
    print(f"sphere, ions coupled: {window.sum()} times, error {err.max():.4f} (M alone {alone.max():.3f})")
    assert window.sum() >= 30
    assert alone.max() > 0.05  # the Donnan modulus matters here
    assert err.max() < 0.01  # the 1 %; measured 0.0059


def test_cylinder_follows_its_series():
    """A free disk (2D plane strain: the cross-section of a long cylinder) on the
    porous-media level, its osmotic pressure stepped by 0.1 % at t = 0 (the ions held: a
    small, linear load): the remaining fraction of its area change against the series of
    :func:`cylinder_series` with D = k M (M, G of the prestretched gel: closed_forms), within
    1 % over t/tau = 0.01 .. 3, tau = a^2 / (alpha_1^2 D) the slowest mode's time.
    Measured 0.0015 of the change (dolfinx 0.5.2)."""
    pi0 = ref.donnan_1to1(2.0, 2.0)["pressure"]
    mech = {"couple_ions": False, "eigen_pressure": 1.001 * pi0}
    s = porous_scene(2, "cylinder", (6.25e-4, 1.25e-4, 1.5), 2.0, mechanics=mech)
    lam, l0 = ref.eigen_stretch_plane_strain(1.001 * pi0)  # the final in-plane stretch
    M, G = ref.moduli(l0)
    alpha, A = cylinder_series(G / M)
    a, Dc = D / 2, K_PERM * M
    tau = a**2 / (alpha[0] ** 2 * Dc)
    t, q = volume_history(s, 2.0, 3.5 * tau, 1e-4 * tau, 0.1 * tau)
    remaining = 1 - (q - 1) / (lam**2 - 1)
    window = (t / tau >= 0.01) & (t / tau <= 3)
    err = np.abs(remaining - series_at(alpha, A, Dc * t / a**2))[window]
    print(f"cylinder: alpha_1 = {alpha[0]:.6f}, {window.sum()} times, largest error {err.max():.4f}")
    assert window.sum() >= 30
    assert err.max() < 0.01  # the 1 %; measured 0.0015
