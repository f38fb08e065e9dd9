"""An independent swelling reference for the tests (not collected by pytest).

Written by hand from the documented energy, sharing no code with gelfem (not free_stress,
gel_energy, donnan_state or bath_concentrations):

Donnan state of a gel with fixed anions c_A (valence -1) in a bath of s mol/m^3 of a binary
salt's formula unit. With x = exp(-F psi_D / RT) every ion is c = c_bath x^z, and the gel's
electroneutrality (sum z c - c_A = 0) is a polynomial in x with one positive root:
    NaCl    c+ = s x,    c- = s / x:      s x^2 - c_A x - s = 0
    CaCl2   Ca = s x^2,  Cl = 2 s / x:    2 s x^3 - c_A x - 2 s = 0
    Na2SO4  Na = 2 s x,  SO4 = s / x^2:   2 s x^3 - c_A x^2 - 2 s = 0
Osmotic pressure pi = RT (sum c_gel - sum c_bath).

Stress balance of a gel stretched by lambda_t (total, from the prepared state) in ``dim``
free directions (the other 3 - dim held at the prestretch), J_t = lambda_0^(3-dim) lambda_t^dim:
the Cauchy stress in a free direction is (1/J_t) lambda_t dW/dlambda_t of
    W = G/2 (I1 - 3 - k ln J) + RT/v1 ((J - phi_p) ln(1 - phi_p/J) + chi phi_p (1 - phi_p/J))
(k = 2 neo-Hookean, k = 1 Flory-Rehner): lambda dW_net/dlambda = G (lambda^2 - k/2), and the
mixing part J dW_mix/dJ = RT/v1 (ln(1 - phi) + phi + chi phi^2) with phi = phi_p / J, so
    sigma(lambda_t) = G (lambda_t^2 - k/2) / J_t + RT/v1 (ln(1 - phi) + phi + chi phi^2) = pi.
The prestretch lambda_0 solves it in 3D in the initial bath (fixed charge c_A0); the
equilibrium stretch lambda (relative to that reference) solves it with lambda_t = lambda_0
lambda in the final bath, the fixed charge diluted to c_A0 / lambda^dim. Q = lambda^dim.
"""

import math

import numpy as np
from scipy.optimize import brentq

R = 8.314462618  # J/(mol K), CODATA 2018

# per salt: species (name, z), ions per formula unit, and the electroneutrality polynomial
# in x (numpy.roots coefficients, highest power first) for salt s and fixed charge cA
SALTS = {
    "NaCl": ((("Na", 1), ("Cl", -1)), (1, 1), lambda s, cA: [s, -cA, -s]),
    "CaCl2": ((("Ca", 2), ("Cl", -1)), (1, 2), lambda s, cA: [2 * s, 0.0, -cA, -2 * s]),
    "Na2SO4": ((("Na", 1), ("SO4", -2)), (2, 1), lambda s, cA: [2 * s, -cA, 0.0, -2 * s]),
}


def species(salt: str, D=1e-7) -> list[dict]:
    return [{"name": n, "z": z, "D": D} for n, z in SALTS[salt][0]]


def donnan(salt: str, s: float, cA: float):
    """(c_gel, c_bath) of the salt's ions, by the polynomial root."""
    (ions, stoich, poly) = SALTS[salt]
    roots = np.roots(poly(s, cA))
    x = max(r.real for r in roots if abs(r.imag) < 1e-12 * abs(r) and r.real > 0)
    c_bath = [n * s for n in stoich]
    c_gel = [cb * x**z for (_, z), cb in zip(ions, c_bath)]
    return c_gel, c_bath


def pressure(salt: str, s: float, cA: float, T: float) -> float:
    c_gel, c_bath = donnan(salt, s, cA)
    return R * T * (sum(c_gel) - sum(c_bath))


def stress(lam_t: float, J_t: float, G, chi, phi_p, v1, T, k: float) -> float:
    phi = phi_p / J_t
    return G * (lam_t**2 - k / 2) / J_t + R * T / v1 * (math.log(1 - phi) + phi + chi * phi**2)


def swelling(
    salt: str,
    s0: float,
    s1: float,
    cA0: float,
    dim: int,
    G=1e4,
    chi=0.5,
    phi_p=0.02,
    v1=1.8e-5,
    T=293.0,
    network="neo-hookean",
    dilute=True,
):
    """(Q, lambda_0): equilibrium swelling ratio relative to the gel in the initial bath s0,
    after the bath changes to s1 (mol/m^3 of the salt's formula unit)."""
    k = {"neo-hookean": 2.0, "flory-rehner": 1.0}[network]
    p0 = pressure(salt, s0, cA0, T)
    l0 = math.exp(
        brentq(
            lambda a: stress(math.exp(a), math.exp(3 * a), G, chi, phi_p, v1, T, k) - p0,
            -1.0,
            1.5,
            xtol=1e-15,
            rtol=1e-15,
        )
    )

    def balance(a):
        lam = math.exp(a)
        cA = cA0 / lam**dim if dilute else cA0
        return stress(l0 * lam, l0**3 * lam**dim, G, chi, phi_p, v1, T, k) - pressure(salt, s1, cA, T)

    lam = math.exp(brentq(balance, -0.5, 0.5, xtol=1e-15, rtol=1e-15))
    return lam**dim, l0
