"""Closed forms and series for the tests: the references that gelfem is checked against.

Written from the physics (PHYSICS.md and the textbooks named below), sharing no code with
gelfem: this module must never import it (test_closed_forms.py checks that, and checks these
forms against published numbers). Not collected by pytest.

Contents
- Donnan equilibrium of a gel with fixed charges in a bath of mobile ions of any valences
  (bracketed root of the gel's electroneutrality), the 1:1 closed form, and the polynomial
  root for NaCl, CaCl2 and Na2SO4 (a second, independent route);
- the interface (surface) potential of the Poisson-Boltzmann double layer (first integral);
- the gel's free energy (network + Flory-Huggins mixing), its stress balance and the
  statistical swelling ratio; the incremental moduli of the prestressed reference;
- Terzaghi's consolidation degree, the slab's and the sphere's diffusion series, the
  Tanaka-Fillmore rate of a sphere with a shear modulus.

Units: SI, concentrations in mol/m^3 (= mM), potentials y in units of RT/F.
"""

import math

import numpy as np
from scipy.optimize import brentq

R = 8.314462618  # J/(mol K), CODATA 2018
F = 96485.33212  # C/mol, CODATA 2018
EPS0 = 8.8541878128e-12  # F/m, CODATA 2018


# ----------------------------------------------------------------------------- Donnan
def _expand_bracket(f, step: float = 1.0, limit: float = 1e4):
    """(lo, hi) around the one root of a function that falls strictly (f(0) > 0: root > 0)."""
    direction = 1.0 if f(0.0) > 0 else -1.0
    a, b = 0.0, direction * step
    while f(b) * direction > 0:
        a, b = b, 2 * b
        if abs(b) > limit:
            raise ValueError("no root within the bracket limit")
    return min(a, b), max(a, b)


def donnan_y(z, c_bath, c_fixed: float, z_fixed: int = -1) -> float:
    """Donnan potential y = F psi_D / RT (gel minus bath): every mobile ion is in equilibrium,
    c_a = c_a,bath exp(-z_a y), and the gel is electroneutral,
        g(y) = sum_a z_a c_a,bath exp(-z_a y) + z_fixed c_fixed = 0.
    g' = -sum z^2 c exp(-z y) < 0: one root, bracketed by expansion from 0 and found by Brent."""
    z = np.asarray(z, float)
    cb = np.asarray(c_bath, float)
    if c_fixed == 0.0:
        return 0.0
    scale = float(np.sum(np.abs(z) * cb)) + abs(c_fixed)

    def g(y):
        return (float(np.sum(z * cb * np.exp(-z * y))) + z_fixed * c_fixed) / scale

    lo, hi = _expand_bracket(g)
    return brentq(g, lo, hi, xtol=1e-300, rtol=1e-15, maxiter=500)


def donnan(z, c_bath, c_fixed: float, z_fixed: int = -1, T: float = 293.0) -> dict:
    """Donnan state: y, c_gel (per species), psi (V) and the osmotic pressure difference
    RT sum (c_gel - c_bath) (Pa)."""
    y = donnan_y(z, c_bath, c_fixed, z_fixed)
    c_gel = [cb * math.exp(-zi * y) for zi, cb in zip(z, c_bath)]
    return {
        "y": y,
        "c_gel": c_gel,
        "psi": y * R * T / F,
        "pressure": R * T * (sum(c_gel) - sum(c_bath)),
    }


def donnan_1to1(c_s: float, c_A: float, T: float = 293.0) -> dict:
    """Closed form for a 1:1 salt c_s and fixed anions c_A (PHYSICS.md): c+ c- = c_s^2,
    c+ = c- + c_A; c- written without cancellation, psi_D = -(RT/F) asinh(c_A / (2 c_s)),
    Delta pi = RT (sqrt(c_A^2 + 4 c_s^2) - 2 c_s)."""
    root = math.sqrt(c_A**2 + 4 * c_s**2)
    c_minus = 2 * c_s**2 / (root + c_A)
    return {
        "c_plus": c_minus + c_A,
        "c_minus": c_minus,
        "y": -math.asinh(c_A / (2 * c_s)),
        "psi": -R * T / F * math.asinh(c_A / (2 * c_s)),
        "pressure": R * T * (root - 2 * c_s),
    }


def donnan_modulus(c_s: float, c_A: float, T: float = 293.0) -> float:
    """Osmotic (Donnan) part of the constrained modulus of a 1:1 gel in a bath c_s during a slow
    load (PHYSICS.md, coupled consolidation): RT c_A^2 / sqrt(c_A^2 + 4 c_s^2), which is
    -d(Delta pi)/dJ at J = 1 for the diluted charge c_A = c_A0 / J."""
    return R * T * c_A**2 / math.sqrt(c_A**2 + 4 * c_s**2)


# per salt: species (name, z), ions per formula unit, and the electroneutrality polynomial
# in x = exp(-y) (numpy.roots coefficients, highest power first) for salt s and fixed anions cA:
#   NaCl    c+ = s x,    c- = s / x:      s x^2 - c_A x - s = 0
#   CaCl2   Ca = s x^2,  Cl = 2 s / x:    2 s x^3 - c_A x - 2 s = 0
#   Na2SO4  Na = 2 s x,  SO4 = s / x^2:   2 s x^3 - c_A x^2 - 2 s = 0
SALTS = {
    "NaCl": ((("Na", 1), ("Cl", -1)), (1, 1), lambda s, cA: [s, -cA, -s]),
    "CaCl2": ((("Ca", 2), ("Cl", -1)), (1, 2), lambda s, cA: [2 * s, 0.0, -cA, -2 * s]),
    "Na2SO4": ((("Na", 1), ("SO4", -2)), (2, 1), lambda s, cA: [2 * s, -cA, 0.0, -2 * s]),
}


def species(salt: str, D=1e-7) -> list[dict]:
    """The salt's ions as scene [[species]] tables."""
    return [{"name": n, "z": z, "D": D} for n, z in SALTS[salt][0]]


def salt_donnan(salt: str, s: float, cA: float):
    """(c_gel, c_bath) of the salt's ions for s mol/m^3 of its formula unit, by the positive
    root of the electroneutrality polynomial (independent of :func:`donnan_y`)."""
    (ions, stoich, poly) = SALTS[salt]
    roots = np.roots(poly(s, cA))
    x = max(r.real for r in roots if abs(r.imag) < 1e-12 * abs(r) and r.real > 0)
    c_bath = [n * s for n in stoich]
    c_gel = [cb * x**z for (_, z), cb in zip(ions, c_bath)]
    return c_gel, c_bath


def salt_pressure(salt: str, s: float, cA: float, T: float) -> float:
    c_gel, c_bath = salt_donnan(salt, s, cA)
    return R * T * (sum(c_gel) - sum(c_bath))


# ------------------------------------------------------------------ Poisson-Boltzmann
def interface_potential(z, c_bath, c_fixed: float, z_fixed: int = -1) -> tuple[float, float]:
    """(y_D, y_0): Donnan and interface potentials of a planar gel/bath double layer (equal
    permittivities). Multiply eps psi'' = -F rho by psi' and integrate from each far field
    (gel: y = y_D, bath: y = 0, y' = 0 there) to the interface; y' is continuous there, so
        sum_a c_a,b (exp(-z_a y_D) - 1) = -z_fixed c_fixed (y_0 - y_D),
    i.e. y_0 = y_D - sum (c_gel - c_bath) / (z_fixed c_fixed); for a 1:1 salt
    y_0 = y_D - tanh(y_D / 2) (Ohshima & Ohki, Biophys. J. 47 (1985) 673)."""
    if c_fixed == 0.0:
        return 0.0, 0.0
    yD = donnan_y(z, c_bath, c_fixed, z_fixed)
    excess = sum(cb * (math.exp(-zi * yD) - 1.0) for zi, cb in zip(z, c_bath))
    return yD, yD - excess / (z_fixed * c_fixed)


def debye_length(ionic_strength: float, T: float = 293.0, eps_r: float = 80.0) -> float:
    """sqrt(eps RT / (2 F^2 I)), I = 1/2 sum z^2 c (mol/m^3)."""
    return math.sqrt(eps_r * EPS0 * R * T / (2 * F**2 * ionic_strength))


# ------------------------------------------------------- gel energy and swelling
NETWORK_K = {"neo-hookean": 2.0, "flory-rehner": 1.0}  # coefficient of ln J in the network


def gel_energy(I1, J, G, chi, phi_p, v1, T, l0: float = 1.0, network: str = "neo-hookean", log=np.log):
    """Free energy per reference volume (Pa) of the gel stretched from its reference (the gel
    equilibrated in the initial bath, reached from the stress-free prepared state by the
    isotropic prestretch l0): with the totals I1_t = l0^2 I1, J_t = l0^3 J,
        W = l0^-3 [ G/2 (I1_t - 3 - k ln J_t)
                    + RT/v1 ((J_t - phi_p) ln(1 - phi_p/J_t) + chi phi_p (1 - phi_p/J_t)) ]
    (k = 2 neo-Hookean, k = 1 Flory's affine network). numpy, complex (complex step) or UFL."""
    k = NETWORK_K[network]
    I1t, Jt = l0**2 * I1, l0**3 * J
    mixing = R * T / v1 * ((Jt - phi_p) * log(1 - phi_p / Jt) + chi * phi_p * (1 - phi_p / Jt))
    return (0.5 * G * (I1t - 3 - k * log(Jt)) + mixing) / l0**3


def stress(lam_t: float, J_t: float, G, chi, phi_p, v1, T, k: float) -> float:
    """Cauchy stress in a free direction of total stretch lam_t (total volume ratio J_t from
    the prepared state): (1/J_t) lam_t dW/dlam_t of the energy above, by hand:
    lam dW_net/dlam = G (lam^2 - k/2), J dW_mix/dJ = RT/v1 (ln(1 - phi) + phi + chi phi^2)."""
    phi = phi_p / J_t
    return G * (lam_t**2 - k / 2) / J_t + R * T / v1 * (math.log(1 - phi) + phi + chi * phi**2)


def prestretch(p0: float, G=1e4, chi=0.5, phi_p=0.02, v1=1.8e-5, T=293.0, network="neo-hookean"):
    """lambda_0: free isotropic (3D) stretch of the prepared state that holds the osmotic
    pressure p0 of the initial bath."""
    k = NETWORK_K[network]
    return math.exp(
        brentq(
            lambda a: stress(math.exp(a), math.exp(3 * a), G, chi, phi_p, v1, T, k) - p0,
            -1.0,
            1.5,
            xtol=1e-15,
            rtol=1e-15,
        )
    )


def swelling_general(
    z, n, s0, s1, cA0, dim, G=1e4, chi=0.5, phi_p=0.02, v1=1.8e-5, T=293.0, network="neo-hookean", dilute=True
):
    """(Q, lambda_0) for ions of valences z and n ions per formula unit (any salt): the
    prestretch holds the initial bath's (s0) Donnan pressure in 3D; the gel then swells by
    lambda in ``dim`` free directions (the others held) until the stress balances the final
    bath's (s1) Donnan pressure of the diluted charge c_A0 / lambda^dim. Q = lambda^dim."""
    k = NETWORK_K[network]

    def pressure(s, cA):
        return donnan(z, [ni * s for ni in n], cA, T=T)["pressure"]

    l0 = prestretch(pressure(s0, cA0), G, chi, phi_p, v1, T, network)

    def balance(a):
        lam = math.exp(a)
        cA = cA0 / lam**dim if dilute else cA0
        return stress(l0 * lam, l0**3 * lam**dim, G, chi, phi_p, v1, T, k) - pressure(s1, cA)

    lo, hi = _expand_bracket(lambda a: -balance(a), step=0.05, limit=8.0)
    return math.exp(brentq(balance, lo, hi, xtol=1e-15, rtol=1e-15)) ** dim, l0


def swelling(salt: str, s0: float, s1: float, cA0: float, dim: int, **material):
    """:func:`swelling_general` for a named salt (NaCl, CaCl2, Na2SO4), e.g. the paper's gel:
    swelling("NaCl", 2.0, 1.0, 2.0, dim) (bath 2 -> 1 mM, c_A0 = 2 mM, G = 10 kPa, chi = 0.5,
    phi_p = 0.02, v1 = 18 cm^3/mol, 293 K: gelfem's defaults)."""
    ions, stoich, _ = SALTS[salt]
    return swelling_general([zi for _, zi in ions], stoich, s0, s1, cA0, dim, **material)


def eigen_stretch_plane_strain(p_e: float) -> tuple[float, float]:
    """(lambda, lambda_0): the in-plane stretch (plane strain, ions decoupled) that holds a
    prescribed osmotic pressure p_e (Pa) in the paper's gel (G = 10 kPa, chi = 0.5, phi_p =
    0.02, 18 cm^3/mol, 293 K, neo-Hookean) from its NaCl 2 mM reference state lambda_0."""
    _, l0 = swelling("NaCl", 2.0, 2.0, 2.0, 3)
    lam = brentq(
        lambda x: stress(l0 * x, l0**3 * x**2, 1e4, 0.5, 0.02, 1.8e-5, 293.0, 2.0) - p_e, 0.5, 2.0, xtol=1e-14
    )
    return lam, l0


def trapped_swelling(c_s0: float, c_s1: float, cA0: float, dim: int, **material) -> float:
    """Q of the instant jump at t = 0+ (1:1 salt): the bath drops from c_s0 to c_s1 while the
    gel's ions are still trapped (their amounts fixed, c = c_gel0 / Q, as the quasi-static
    level's ions that move with the network); the network then holds
    RT ((c+_0 + c-_0) / Q - 2 c_s1), the osmotic pressure of the trapped ions."""
    net = material.get("network", "neo-hookean")
    mat = [
        material.get(k, d)
        for k, d in (("G", 1e4), ("chi", 0.5), ("phi_p", 0.02), ("v1", 1.8e-5), ("T", 293.0))
    ]
    d0 = donnan_1to1(c_s0, cA0, mat[-1])
    l0 = prestretch(d0["pressure"], *mat, network=net)
    trapped = d0["c_plus"] + d0["c_minus"]

    def balance(a):
        lam = math.exp(a)
        return stress(l0 * lam, l0**3 * lam**dim, *mat, NETWORK_K[net]) - R * mat[-1] * (
            trapped / lam**dim - 2 * c_s1
        )

    lo, hi = _expand_bracket(lambda a: -balance(a), step=0.05, limit=8.0)
    return math.exp(brentq(balance, lo, hi, xtol=1e-15, rtol=1e-15)) ** dim


def moduli(l0: float, G=1e4, chi=0.5, phi_p=0.02, v1=1.8e-5, T=293.0, network="neo-hookean"):
    """(M, G_inc): constrained (uniaxial) and shear moduli of the prestressed reference,
    second derivatives of ``gel_energy`` (complex step of a central difference): M = W''(1) of
    a uniaxial stretch (I1 = lam^2 + 2, J = lam), G_inc = d^2W/dgamma^2 of a simple shear
    (I1 = 3 + gamma^2, J = 1; the pore pressure's work vanishes there). M in closed form:
    :func:`constrained_modulus`."""
    h, d = 1e-30, 1e-4
    mat = (G, chi, phi_p, v1, T, l0, network)

    def uni(lam):
        return gel_energy(lam**2 + 2, lam, *mat).imag / h

    def shear(g):
        return gel_energy(3 + g**2, 1.0 + 0j, *mat).imag / h

    M = (uni(1 + d + 1j * h) - uni(1 - d + 1j * h)) / (2 * d)
    Gi = (shear(d + 1j * h) - shear(-d + 1j * h)) / (2 * d)
    return M, Gi


def constrained_modulus(l0: float, G=1e4, chi=0.5, phi_p=0.02, v1=1.8e-5, T=293.0, network="neo-hookean"):
    """W''(1) of the uniaxial energy by hand: the network G (l0^2 + k/2) / l0^3 plus the mixing
    RT/v1 l0^3 f''(l0^3), f(x) = (x - phi_p) ln(1 - phi_p/x) + chi phi_p (1 - phi_p/x)."""
    k = NETWORK_K[network]
    x = l0**3
    f2 = phi_p**2 / (x**2 * (x - phi_p)) - 2 * chi * phi_p**2 / x**3
    return G * (l0**2 + k / 2) / l0**3 + R * T / v1 * x * f2


# ------------------------------------------------------------- diffusion series
def terzaghi_degree(T: float, terms: int = 400) -> float:
    """Terzaghi's degree of consolidation U(T) of a layer drained on one face (impermeable on
    the other), T = c_v t / H^2: 1 - sum 8/((2m+1)^2 pi^2) exp(-(2m+1)^2 pi^2 T / 4).
    Textbook values: U(0.197) = 0.50, U(0.848) = 0.90 (e.g. Craig's Soil Mechanics)."""
    m = np.arange(terms)
    return float(
        1 - np.sum(8 / ((2 * m + 1) ** 2 * np.pi**2) * np.exp(-((2 * m + 1) ** 2) * np.pi**2 * T / 4))
    )


def terzaghi_time(U: float) -> float:
    """The time factor T at which Terzaghi's degree reaches U (the series inverted)."""
    return brentq(lambda T: terzaghi_degree(T) - U, 1e-12, 10.0, xtol=1e-14, rtol=1e-14)


def slab_remaining(D: float, a: float, t: float, terms: int = 400) -> float:
    """Mean remaining fraction of a slab of half-thickness a (value held on both faces from
    t = 0): 1 - Terzaghi's degree at T = D t / a^2 (the same series)."""
    return 1.0 - terzaghi_degree(D * t / a**2, terms)


def slab_profile(xi, T: float, terms: int = 400):
    """Remaining fraction theta(x, t) in a slab -a < x < a (value held on both faces from
    t = 0, 1 inside before), xi = x / a, T = D t / a^2 (Crank, ch. 4, the plane sheet):
    sum 4 (-1)^k / ((2k+1) pi) cos((2k+1) pi xi / 2) exp(-(2k+1)^2 pi^2 T / 4)."""
    k = np.arange(terms)[:, None]
    lam = (2 * k + 1) * np.pi / 2
    xi = np.atleast_1d(np.asarray(xi, float))[None, :]
    theta = np.sum(4 * (-1.0) ** k / ((2 * k + 1) * np.pi) * np.cos(lam * xi) * np.exp(-(lam**2) * T), axis=0)
    return theta if theta.size > 1 else float(theta[0])


def sphere_remaining(t_over_tau: float, terms: int = 2000) -> float:
    """Tanaka-Fillmore (1979), G = 0: remaining fraction of a sphere's volume change
    (6/pi^2) sum n^-2 exp(-n^2 t/tau), tau = a^2/(pi^2 D); Crank's sphere series (The
    Mathematics of Diffusion, ch. 6: the sphere with a constant surface concentration)."""
    n = np.arange(1, terms + 1)
    return float(6 / np.pi**2 * np.sum(np.exp(-(n**2) * t_over_tau) / n**2))


def tanaka_fillmore_alpha(G_over_M: float) -> float:
    """alpha_1 of a sphere with a shear modulus (Tanaka-Fillmore / Li-Tanaka): the slowest rate
    is (D/a^2) alpha_1^2, D = k M, where G/M = alpha^2 / (4 - 4 alpha cot alpha) on (0, pi)
    (G -> 0: alpha -> pi, the diffusion rate pi^2 D/a^2)."""
    if G_over_M <= 0.0:
        return math.pi
    return brentq(lambda x: x**2 / (4 - 4 * x / math.tan(x)) - G_over_M, 1e-6, math.pi - 1e-12, xtol=1e-15)


def ambipolar(z, D) -> float:
    """Electroneutral diffusivity of one binary salt (no fixed charge): zero current and
    z+ c+ = -z- c- give D+ D- (z+ - z-) / (z+ D+ - z- D-)."""
    (zp, zm), (Dp, Dm) = z, D
    return Dp * Dm * (zp - zm) / (zp * Dp - zm * Dm)


# ------------------------------------------- gel + bath without the double layer (1:1)
def interface_cl(c_bath: float, c_A: float) -> float:
    """Gel-side Cl- in Donnan equilibrium with a 1:1 bath c_bath (no cancellation)."""
    return 2 * c_bath**2 / (math.sqrt(c_A**2 + 4 * c_bath**2) + c_A)


def planar_interface(c_gel0: float, c_bath1: float, c_A: float) -> tuple[float, float]:
    """Early times of a gel (Cl- c_gel0) put into a bath c_bath1, equal D, planar: the
    self-similar solution (erf profiles in x / sqrt(D t) on both sides) keeps the interface at
    constant (gel Cl-, bath salt) = (f(c_b), c_b) with equal fluxes, c_gel0 - f(c_b) = c_b -
    c_bath1 (the gel's Cl- flux is plain diffusion, the bath's salt diffuses at the ambipolar
    D = D), f the Donnan relation. Returns (gel-side Cl-, bath-side salt)."""
    c_b = brentq(lambda c: c_gel0 - interface_cl(c, c_A) - (c - c_bath1), 0.0, c_gel0 + c_bath1 + c_A)
    return interface_cl(c_b, c_A), c_b


def gel_bath_1d(
    c_gel0: float,
    c_bath0: float,
    c_far: float,
    c_A: float,
    D: float,
    a: float,
    L: float,
    t_end: float,
    n: int = 100,
):
    """A small reference solver (finite volumes + scipy's BDF): the 1D half gel 0 < x < a
    (symmetry at 0) in a bath a < x < L held at c_far on x = L, 1:1 salt of equal D, the
    double layer a jump (thin-layer limit, PHYSICS.md): in the gel Cl- diffuses plainly (the
    uniform fixed charge leaves no field), in the bath the salt diffuses at the ambipolar D,
    and on the interface the gel's Cl- g is the Donnan value of the bath's salt c, with the
    Cl- flux continuous. Cells of one size h on both sides, so the interface conditions
    (c_g - g) = (c - c_b) (equal half-cell fluxes) and g (g + c_A) = c^2 give, with
    A = c_g + c_b, c = A (A + c_A) / (2 A + c_A). Starts from gel Cl- c_gel0 and bath salt
    c_bath0. Returns (x of the gel cells, their Cl-, the gel-mean Cl-) at t_end."""
    from scipy.integrate import solve_ivp

    h = a / n
    nb = int(round((L - a) / h))
    assert abs(nb * h - (L - a)) < 1e-9 * L, "choose n so that the bath is a whole number of cells"

    def rhs(_, u):
        cg, cb = u[:n], u[n:]
        A = cg[-1] + cb[0]
        c_bi = A * (A + c_A) / (2 * A + c_A)
        q = D * (c_bi - cb[0]) / (h / 2)  # Cl- flux from the interface into the bath
        f = np.zeros(n + nb + 1)  # fluxes at the cell faces, gel then bath
        f[1:n] = -D * np.diff(cg) / h
        f[n] = q
        f[n + 1 : n + nb] = -D * np.diff(cb) / h
        f[n + nb] = -D * (c_far - cb[-1]) / (h / 2)
        return -np.diff(f) / h

    from scipy.sparse import diags

    u0 = np.concatenate([np.full(n, c_gel0), np.full(nb, c_bath0)])
    m = n + nb
    sparsity = diags([np.ones(m - 1), np.ones(m), np.ones(m - 1)], [-1, 0, 1]).tolil()
    sparsity[n - 1, n] = sparsity[n, n - 1] = 1  # the interface couples the two sides
    sol = solve_ivp(rhs, (0.0, t_end), u0, method="BDF", rtol=1e-9, atol=1e-12, jac_sparsity=sparsity)
    assert sol.success, sol.message
    cg = sol.y[:n, -1]
    return (np.arange(n) + 0.5) * h, cg, float(cg.mean())


def tanaka_fillmore_remaining(T, G_over_M: float, terms: int = 400) -> np.ndarray:
    """Remaining fraction of a sphere's volume change at T = D t / a^2 (D = k M), with a
    shear modulus: linear poroelasticity, incompressible constituents, a free drained
    surface. The volumetric strain diffuses, de/dt = D lap e, and the surface's sigma_rr = 0
    ties e(a) to the mean strain: M e(a) - 4G/3 e_mean = K e_inf (K = M - 4G/3). The residues
    of its Laplace transform give R = sum B_n exp(-alpha_n^2 T) with
    alpha^2 sin alpha = 4 (G/M) S, S = sin alpha - alpha cos alpha, and
    B_n = -6 (K/M) S / (alpha^3 [cos alpha - 4 (G/M) (sin alpha / alpha - 2 S / alpha^3)])
    (G = 0: Crank's 6 / (n pi)^2, alpha_n = n pi; alpha_1 as ``tanaka_fillmore_alpha``)."""
    g = G_over_M

    def f(a):
        return a**2 * np.sin(a) - 4 * g * (np.sin(a) - a * np.cos(a))

    x = np.linspace(1e-3, (terms + 1) * math.pi, 200 * (terms + 1))
    fx = f(x)
    al = np.array([brentq(f, a, b, xtol=1e-14) for a, b, fa, fb in zip(x, x[1:], fx, fx[1:]) if fa * fb < 0])
    al = al[:terms]
    S = np.sin(al) - al * np.cos(al)
    B = -6 * (1 - 4 * g / 3) * S / (al**3 * (np.cos(al) - 4 * g * (np.sin(al) / al - 2 * S / al**3)))
    return np.array([float(np.sum(B * np.exp(-(al**2) * t))) for t in np.atleast_1d(T)])
