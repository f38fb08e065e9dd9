"""The tests' own references (closed_forms.py) against published numbers and against a second,
independent route each: the Donnan table of PHYSICS.md, Terzaghi's textbook values, Crank's
sphere, the Ohshima-Ohki surface potential with a Poisson-Boltzmann profile solved here, and
the free-energy stress balance against its derivative. closed_forms must not import gelfem."""

import ast
import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

import closed_forms as cf
from conftest import ROOT


def test_closed_forms_do_not_import_gelfem():
    tree = ast.parse((ROOT / "tests" / "closed_forms.py").read_text())
    names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    names += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert names and not [m for m in names if m.split(".")[0] == "gelfem"], names


@pytest.mark.parametrize(
    "c_s,c_plus,c_minus,psi_mV,dpi",
    [(2.0, 3.236068, 1.236068, -12.15, 1150), (1.0, 2.414214, 0.414214, -22.25, 2018)],
)
def test_donnan_table_of_physics_md(c_s, c_plus, c_minus, psi_mV, dpi):
    """PHYSICS.md's table (c_A = 2 mM, 293 K), to its printed digits, by all three routes:
    the 1:1 closed form, the bracketed root for any valences and the NaCl polynomial."""
    a = cf.donnan_1to1(c_s, 2.0)
    b = cf.donnan((1, -1), (c_s, c_s), 2.0)
    c_gel, _ = cf.salt_donnan("NaCl", c_s, 2.0)
    for cp, cm in ((a["c_plus"], a["c_minus"]), b["c_gel"], c_gel):
        assert cp == pytest.approx(c_plus, abs=5e-7) and cm == pytest.approx(c_minus, abs=5e-7)
    assert a["psi"] * 1e3 == pytest.approx(psi_mV, abs=0.005)
    assert b["psi"] * 1e3 == pytest.approx(psi_mV, abs=0.005)
    assert a["pressure"] == pytest.approx(dpi, abs=0.5) and b["pressure"] == pytest.approx(dpi, abs=0.5)
    assert b["y"] == pytest.approx(a["y"], rel=1e-14)  # reached 0 (1.3e-16)


@pytest.mark.parametrize("salt", ["NaCl", "CaCl2", "Na2SO4"])
def test_donnan_bracketed_root_is_the_polynomial_root(salt):
    """Any valences by the bracketed root against the salt's electroneutrality polynomial."""
    ions, n, _ = cf.SALTS[salt]
    z = [zi for _, zi in ions]
    for s, cA in ((2.0, 2.0), (1.0, 2.0), (0.1, 5.0), (10.0, 1e-3), (1e-3, 100.0)):
        poly, c_bath = cf.salt_donnan(salt, s, cA)
        root = cf.donnan(z, c_bath, cA)["c_gel"]
        assert root == pytest.approx(poly, rel=1e-13)  # reached 3.3e-15
        assert sum(zi * c for zi, c in zip(z, root)) == pytest.approx(cA, rel=1e-13)


def test_terzaghi_textbook_values():
    """U(T) of a layer drained on one face: the textbook table (Craig's Soil Mechanics, Das):
    U(0.2) = 0.504, T(50 %) = 0.197, T(90 %) = 0.848; early times U = 2 sqrt(T/pi)."""
    assert cf.terzaghi_degree(0.2) == pytest.approx(0.504, abs=5e-4)
    assert cf.terzaghi_time(0.5) == pytest.approx(0.197, abs=5e-4)
    assert cf.terzaghi_time(0.9) == pytest.approx(0.848, abs=5e-4)
    for T in (1e-4, 1e-3, 1e-2):  # exact up to exp(-1/T) terms
        assert cf.terzaghi_degree(T, terms=4000) == pytest.approx(2 * math.sqrt(T / math.pi), rel=1e-10)


def test_sphere_series_is_cranks_short_time_form_and_half_time():
    """Crank (The Mathematics of Diffusion, ch. 6: the sphere, and its short-time form): the sphere's
    uptake M_t/M_inf = 6 sqrt(Dt/(pi a^2)) - 3 Dt/a^2 (up to exp(-a^2/Dt)), half at
    Dt/a^2 = 0.0305. With t/tau = pi^2 D t / a^2 (Tanaka-Fillmore's tau)."""
    for x in (1e-4, 1e-3, 1e-2):  # x = D t / a^2
        uptake = 1 - cf.sphere_remaining(math.pi**2 * x, terms=20000)
        assert uptake == pytest.approx(6 * math.sqrt(x / math.pi) - 3 * x, rel=5e-14)  # reached 4.7e-15
    half = [x for x in np.linspace(0.0300, 0.0310, 1001) if cf.sphere_remaining(math.pi**2 * x) <= 0.5][0]
    assert half == pytest.approx(0.0305, abs=5e-5)
    assert cf.sphere_remaining(0.0) == pytest.approx(1.0, abs=4e-4)  # the series' tail 6/(pi^2 N)


def test_tanaka_fillmore_alpha_limits():
    """G -> 0: alpha_1 -> pi (pure diffusion); the root satisfies its relation; G/M -> 3/4
    (K -> 0) slows the slowest mode to zero."""
    assert cf.tanaka_fillmore_alpha(1e-9) == pytest.approx(math.pi, rel=1e-6)
    for g in (0.1, 0.3, 0.5, 0.7):
        a = cf.tanaka_fillmore_alpha(g)
        assert a**2 / (4 - 4 * a / math.tan(a)) == pytest.approx(g, rel=1e-12)
    assert cf.tanaka_fillmore_alpha(0.749) < 0.2
    alphas = [cf.tanaka_fillmore_alpha(g) for g in (0.1, 0.3, 0.5, 0.7)]
    assert all(a > b for a, b in zip(alphas, alphas[1:]))


def _pb_profile(z, c_bath, c_fixed, depth=30.0):
    """Poisson-Boltzmann across a planar gel/bath interface solved here with scipy: x in bath
    Debye lengths (gel x < 0), c in units of the bath ionic strength, 2 y'' = -rho(y)."""
    z = np.asarray(z, float)
    cb = np.asarray(c_bath, float)
    strength = 0.5 * float(np.sum(z**2 * cb))

    def rho(y, gel):
        return (np.sum((z * cb)[:, None] * np.exp(-np.outer(z, y)), axis=0) - gel * c_fixed) / strength

    yD = cf.donnan_y(z, cb, c_fixed)

    def rhs(s, u):  # s in [0, 1]: gel x = -depth (1 - s), bath x = depth s
        return np.vstack(
            [depth * u[1], -depth * rho(u[0], 1.0) / 2, depth * u[3], -depth * rho(u[2], 0.0) / 2]
        )

    def bc(ua, ub):  # deep gel at Donnan, far bath at 0, y and y' continuous at the interface
        return np.array([ua[0] - yD, ub[2], ub[0] - ua[2], ub[1] - ua[3]])

    s = np.linspace(0, 1, 300)
    guess = np.vstack([np.full_like(s, yD), 0 * s, yD / 2 * np.exp(-depth * s), 0 * s])
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=200000)
    assert sol.success, sol.message
    return float(sol.y[0][-1]), float(sol.y[1][-1]), strength


@pytest.mark.parametrize("z,c_bath,c_fixed", [((1, -1), (1.0, 1.0), 2.0), ((2, -1), (1.0, 2.0), 5.0)])
def test_interface_potential_against_a_poisson_boltzmann_profile(z, c_bath, c_fixed):
    """The first-integral interface potential against the profile solved here; for 1:1 the
    Ohshima-Ohki form y_0 = y_D - tanh(y_D/2) and its published limits (low charge: half the
    Donnan potential; high charge: y_D - y_0 -> 1). Grahame: the bath side's field at the
    interface is y'(0) = -sign(y_0) sqrt(sum c_b (exp(-z y_0) - 1) / I) in bath Debye units."""
    yD, y0 = cf.interface_potential(z, c_bath, c_fixed)
    y0_bvp, dy0, strength = _pb_profile(z, c_bath, c_fixed)
    assert y0_bvp == pytest.approx(y0, rel=1e-10)  # reached 8e-15; solve_bvp's tol is 1e-10
    grahame = -np.sign(y0) * math.sqrt(
        sum(cb * (math.exp(-zi * y0) - 1) for zi, cb in zip(z, c_bath)) / strength
    )
    assert dy0 == pytest.approx(grahame, rel=1e-10)  # reached 5e-15
    if z == (1, -1):
        assert y0 == pytest.approx(yD - math.tanh(yD / 2), rel=1e-14)
        # the paper's final state (1 mM, c_A = 2 mM, 293 K): psi_0 = -11.80 mV, psi_D = -22.25 mV
        assert y0 * cf.R * 293.0 / cf.F * 1e3 == pytest.approx(-11.80, abs=5e-3)
    small = cf.interface_potential((1, -1), (1.0, 1.0), 1e-4)
    assert small[1] / small[0] == pytest.approx(0.5, rel=1e-8)
    large = cf.interface_potential((1, -1), (1.0, 1.0), 1e6)
    assert large[0] - large[1] == pytest.approx(-1.0, abs=3e-6)  # approached as 2 c_s/c_A = 2e-6


@pytest.mark.parametrize("network", ["neo-hookean", "flory-rehner"])
def test_stress_is_the_derivative_of_the_energy(network):
    """The hand-written stress balance is (1/J) lam dW/dlam of the energy (complex step), the
    moduli are its second derivatives (closed form vs numerical), and the prestretch holds the
    initial bath's Donnan pressure."""
    k = cf.NETWORK_K[network]
    mat = (1e4, 0.5, 0.02, 1.8e-5, 293.0)
    p0 = cf.donnan_1to1(2.0, 2.0)["pressure"]
    l0 = cf.prestretch(p0, *mat, network=network)
    for dim, lam in ((1, 1.03), (2, 1.05), (3, 0.98)):
        h = 1e-30
        lc = lam + 1j * h
        W = cf.gel_energy(dim * lc**2 + (3 - dim), lc**dim, *mat, l0=l0, network=network).imag / h
        sigma = lam * W / (dim * lam**dim)  # per free direction, Cauchy: divide by J
        J_t = l0**3 * lam**dim
        # reached 2.5e-12: the stress is a difference of terms ~RT/v1 = 1.4e8 Pa
        assert cf.stress(l0 * lam, J_t, *mat, k) == pytest.approx(sigma, rel=2e-11)
    assert cf.stress(l0, l0**3, *mat, k) == pytest.approx(p0, rel=2e-11)  # reached 2.5e-12 (root)
    M, G_inc = cf.moduli(l0, *mat, network=network)
    # reached 4.5e-9 and 1.0e-8: the central difference of step 1e-4
    assert M == pytest.approx(cf.constrained_modulus(l0, *mat, network=network), rel=1e-7)
    assert 0 < G_inc < M


@pytest.mark.parametrize("salt", ["NaCl", "CaCl2", "Na2SO4"])
def test_swelling_ratio_by_both_donnan_routes(salt):
    """The statistical swelling of the paper's gel (2 -> 1 mM, c_A0 = 2 mM) in 1, 2, 3 free
    directions: the bracketed-root balance against one solved here with the salt's polynomial
    root; for NaCl the values the demos print (plane strain 1.0793, 3D 1.1127)."""
    from scipy.optimize import brentq

    mat = (1e4, 0.5, 0.02, 1.8e-5, 293.0)
    Q = []
    for dim in (1, 2, 3):
        q, l0 = cf.swelling(salt, 2.0, 1.0, 2.0, dim)
        assert cf.stress(l0, l0**3, *mat, 2.0) == pytest.approx(
            cf.salt_pressure(salt, 2.0, 2.0, 293.0),
            rel=5e-11,  # reached 8.5e-12 (np.roots)
        )

        def balance(a):
            lam = math.exp(a)
            return cf.stress(l0 * lam, l0**3 * lam**dim, *mat, 2.0) - cf.salt_pressure(
                salt, 1.0, 2.0 / lam**dim, 293.0
            )

        lam = math.exp(brentq(balance, -0.5, 0.5, xtol=1e-15, rtol=1e-15))
        assert q == pytest.approx(lam**dim, rel=1e-11)  # reached 2.6e-13
        Q.append(q)
    assert 1.009 < Q[0] < Q[1] < Q[2]  # more free directions, more swelling
    if salt == "NaCl":
        assert Q[1] == pytest.approx(1.0793, abs=5e-5)  # demos/porous_media.toml, swelling.toml
        assert Q[2] == pytest.approx(1.1127, abs=5e-5)  # demos/cube_de.toml
    assert cf.swelling(salt, 2.0, 2.0, 2.0, 3)[0] == pytest.approx(1.0, abs=1e-12)  # reached 1.2e-13


def test_tanaka_fillmore_series_with_shear():
    """The full series: G = 0 is Crank's sphere; with G its slowest rate is the one of
    tanaka_fillmore_alpha, and at T = 0 the coefficients sum to 1 (to the tail, ~1/terms)."""
    T = np.array([1e-3, 1e-2, 0.1, 0.5])
    crank = [cf.sphere_remaining(t * math.pi**2) for t in T]  # its time is t / tau = pi^2 T
    assert cf.tanaka_fillmore_remaining(T, 0.0) == pytest.approx(crank, rel=1e-10)
    g = 0.52
    R = cf.tanaka_fillmore_remaining([2.0, 3.0], g)
    assert math.log(R[0] / R[1]) == pytest.approx(cf.tanaka_fillmore_alpha(g) ** 2, rel=1e-9)
    assert cf.tanaka_fillmore_remaining([0.0], g, terms=2000)[0] == pytest.approx(1.0, abs=2e-4)
