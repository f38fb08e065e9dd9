"""Issue 36 item 3: a gel strip bends between electrodes (the linear theory of Doi,
Matsumoto and Hirose, Macromolecules 25 (1992) 5504).

The scene: a strip (2D plane strain, length L = 0.6 mm along x, thickness h = 0.1 mm along
y, c_A = 0.25 mM fixed anions) clamped at its end x = -L/2, in 1 mM NaCl between two parallel
plate reversible electrodes, the bath's faces y- and y+ (0.1 mm from the strip's faces); a
current density i enters at y- and leaves at y+ (the far bath, psi = 0, on the faces x+-).
Chemo-electro-mechanical level. ``physics.permittivity_scaling`` widens the Debye length
(eps -> s eps, lambda_D -> sqrt(s) lambda_D: here 10 um at 1 mM, h/10) so that a coarse mesh
resolves the double layers; it changes only the thin charged layers at the strip's faces, not
the electroneutral interior nor the concentration polarisation that bends the strip. The
double layers' own osmotic deficit, at the faces (the largest lever arm), is the one effect
the linear theory leaves out: a share ~ (c_A/c_s) lambda_D/h of the curvature (measured: 19 %
at c_A = 2 mM, lambda_D = h/20), hence the weakly charged gel here.

Which way it bends (derived, then checked): in the gel the current is carried mostly by its
counterions Na+ (transport number c+/(c+ + c-) = 0.56 at the Donnan state, equal
diffusivities), in the bath by both ions (0.5). At the strip's y- face more Na+ leaves the
bath into the gel than migration brings to the face, and fewer Cl- leave the gel than
migration takes away: the salt there is depleted; at the y+ face it accumulates
(concentration polarisation of an ion-exchange membrane). On this level the gel's solvent is
the far bath's (no solvent transport, its chemical potential that of the far bath): the
local osmotic pressure is the ions' excess over the far bath, RT (c+ + c- - 2 c_far), which
rises with the local salt. The y+ face swells, the y- face shrinks: the strip curves towards
y- (towards the electrode where the current enters), kappa < 0, tip deflection < 0. (A gel
whose solvent equilibrated with the bath next to it, pi = RT (c+ + c- - 2 c_s), would bend
the other way: that pressure falls as the salt rises, for any fixed charge.)

Reference (written here, no gelfem function): each face's free swelling strain
eps = lambda(c_s) - 1 of the local state, lambda the plane-strain free stretch (from the
reference state, the gel equilibrated in 1 mM) of a gel element in Donnan equilibrium with
the salt c_s = sqrt(c+ c-) of its face (c+ c- is the same on both sides of a Donnan
interface), from the Flory-Rehner balance with a neo-Hookean network:
    G (lambda_t^2 - 1)/J_t + RT/v1 (ln(1 - phi) + phi + chi phi^2) = RT (c+ + c- - 2 c_far),
    lambda_t = lambda_0 lambda (in plane), J_t = lambda_0^3 lambda^2, phi = phi_p / J_t,
    c+- = (sqrt(c_A^2 + 4 c_s^2) +- c_A)/2, c_A = c_A0 / lambda^2,
lambda_0 the isotropic prestretch of the prepared gel to the reference (the same balance in
3D at 1 mM). Linear theory: kappa = (eps_y- - eps_y+) / h (positive: the y- face longer),
for a strain linear through the thickness; in general (a beam with an eigenstrain profile)
kappa = -12/h^3 int eps(y) y dy, here from the local strains of every node of the far half.
The computed profile is not linear (flatter near the faces), so the faces' form is 13 % off;
the thickness form is the test's reference, against the strip's 2 w_tip/L^2 (to 5 %) and the
fitted w'' of its far half (to 10 %: that fit takes in the free end's Saint-Venant zone).
The faces' strains are taken as changes since t = 0 (the double layers' own stress bends a
mesh that is not exactly symmetric by a little before the current flows).
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import summaries_serial_and_two_ranks
from gelfem import scene as scn
from gelfem.view import read_xdmf

R, T, V1 = 8.314462618, 293.0, 1.8e-5
G, CHI, PHI_P, C_A0 = 1.0e4, 0.5, 0.05, 0.25
H, L = 1e-4, 6e-4
C_FAR = 1.0  # mol/m^3, the far bath's NaCl


def strip_scene(i=0.1, end=0.3):
    return {
        "model": "chemo-electro-mechanical",
        "geometry": {
            "dim": 2,
            "shape": "strip",
            "gel": [L, H],
            "bath": [L + 4 * H, 3 * H],
            "symmetry": "none",
            "interface_size": 5e-6,
            "bulk_size": 5e-5,
        },
        "gel": {"fixed_charge": C_A0, "shear_modulus": G, "chi": CHI, "polymer_fraction": PHI_P},
        "bath": {"salt_initial": 1.0, "salt": 1.0},
        "mechanics": {"boundary": "clamped-end"},
        "physics": {"permittivity_scaling": 1.1e6},
        "time": {"end": end, "dt_initial": 1e-3, "scheme": "dG1"},
        "output": {"xdmf": True, "png": False},
        "electrodes": [
            {"boundary": "y-", "kind": "reversible", "amplitude": i},
            {"boundary": "y+", "kind": "reversible", "amplitude": -i},
        ],
    }


def ion_pressure(c_a: float, c_s: float, c_far: float = C_FAR) -> float:
    """RT (c+ + c- - 2 c_far): the ions of the Donnan state of fixed anions c_a with a 1:1
    salt c_s, their excess over the far bath's c_far (whose solvent the gel's is)."""
    return R * T * (math.sqrt(c_a * c_a + 4 * c_s * c_s) - 2 * c_far)


def network_and_mixing(stretch_in_plane: float, j_t: float) -> float:
    phi = PHI_P / j_t
    return G * (stretch_in_plane**2 - 1) / j_t + R * T / V1 * (math.log(1 - phi) + phi + CHI * phi**2)


def prestretch(c_s0: float = 1.0) -> float:
    """lambda_0: the prepared gel swollen freely (3D) in c_s0, its fixed charge then C_A0."""
    return brentq(
        lambda l0: network_and_mixing(l0, l0**3) - ion_pressure(C_A0, c_s0), 1.0001, 3**0.5, xtol=1e-14
    )


def free_stretch(c_s: float, l0: float, c_far: float = C_FAR) -> float:
    """The plane-strain free stretch, from the reference, of a gel element in salt c_s."""

    def balance(lam):
        return network_and_mixing(l0 * lam, l0**3 * lam**2) - ion_pressure(C_A0 / lam**2, c_s, c_far)

    return brentq(balance, 0.5, 2.0, xtol=1e-15)


def far_half(snap) -> np.ndarray:
    """The strip's nodes of the half away from the clamp (0 <= x <= L/2)."""
    p = snap.points
    return (p[:, 0] >= 0.0) & (p[:, 0] <= L / 2 + 1e-9) & (np.abs(p[:, 1]) <= H / 2 + 1e-9)


def local_salt(snap, at) -> np.ndarray:
    return np.sqrt(snap.fields["c_Na [mol/m^3]"][at] * snap.fields["c_Cl [mol/m^3]"][at])


def face_salt(snap, y: float) -> float:
    """sqrt(c+ c-) of the strip's face y = +-h/2, the mean over its nodes of the far half."""
    on = far_half(snap) & (np.abs(snap.points[:, 1] - y) < 1e-9)
    assert on.sum() >= 5
    return float(local_salt(snap, on).mean())


def linear_theory(snap, first, l0: float) -> tuple[float, float]:
    """(kappa from the faces, (eps_y- - eps_y+)/h; kappa from the whole thickness,
    -12/h^3 int eps y dy, the same for a linear profile) of the strains since ``first``."""
    eps = {
        y: free_stretch(face_salt(snap, y), l0) - free_stretch(face_salt(first, y), l0)
        for y in (-H / 2, H / 2)
    }
    at = far_half(snap)
    d = [
        free_stretch(c1, l0) - free_stretch(c0, l0)
        for c0, c1 in zip(local_salt(first, at), local_salt(snap, at))
    ]
    edges = np.linspace(-H / 2, H / 2, 41)  # the nodes' strains, a mean in each of 40 layers
    layer = np.clip(np.digitize(snap.points[at, 1], edges) - 1, 0, 39)
    mean = np.array([np.mean(np.array(d)[layer == k]) for k in range(40)])
    y = (edges[1:] + edges[:-1]) / 2
    return (eps[-H / 2] - eps[H / 2]) / H, float(-12 / H**3 * np.sum(mean * y) * H / 40)


def test_linear_theory_reference_is_the_reference_state():
    l0 = prestretch()
    assert free_stretch(1.0, l0) == pytest.approx(1.0, abs=1e-12)
    assert free_stretch(1.1, l0) > 1.0 > free_stretch(0.9, l0)  # more ions, more swelling


def test_strip_bends_between_reversible_electrodes_as_the_linear_theory(tmp_path):
    from gelfem.fem import driver

    summary = driver.run(scn.parse(strip_scene()), tmp_path)
    snap = read_xdmf(tmp_path / "fields.xdmf", None)
    first = read_xdmf(tmp_path / "fields.xdmf", 0.0)
    rows = np.genfromtxt(tmp_path / "history.csv", delimiter=",", names=True)
    faces, thickness = linear_theory(snap, first, prestretch())
    kappa = summary["strip"]["curvature"] - rows["curvature_1m"][0]
    mean = summary["strip"]["mean_curvature"] - rows["mean_curvature_1m"][0]  # 2 w_tip / L^2
    tip = summary["strip"]["tip_deflection"] - rows["tip_deflection_m"][0]
    assert faces < 0 and thickness < 0 and kappa < 0 and mean < 0 and tip < 0
    assert mean == pytest.approx(thickness, rel=0.05)  # measured 2.3 % (1.7 % at lambda_D = h/20)
    assert kappa == pytest.approx(thickness, rel=0.1)  # measured 7.0 % (6.5 %): the end zones
    assert kappa == pytest.approx(faces, rel=0.2)  # measured 13 % (10 %): the profile is not linear


@pytest.mark.mpi
def test_strip_bending_under_two_ranks_is_the_serial(tmp_path):
    """The strip's outputs gather the gel's nodes of every rank: mpirun -n 2 gives the serial."""
    d = strip_scene(end=0.03)
    d["output"]["xdmf"] = False
    ser, par = summaries_serial_and_two_ranks(tmp_path, d)
    assert ser["strip"]["tip_deflection"] < 0
    for key, v in ser["strip"].items():
        assert par["strip"][key] == pytest.approx(v, rel=1e-6), key  # 7e-9 measured at t = 0.3 s


# ---- Which way it bends: Doi, Matsumoto and Hirose's local equilibrium (levels.md) ----
def local_equilibrium_stretch(c_s: float, l0: float) -> float:
    """The free stretch of a gel element whose solvent equilibrated with the salt c_s next to
    it (Doi et al.'s face): the balance above with the bath's osmotic pressure that of c_s."""
    return free_stretch(c_s, l0, c_far=c_s)


def doi_curvature(snap, first, l0: float) -> float:
    """(eps_y- - eps_y+)/h of the two faces in local equilibrium with their salt, since ``first``."""
    eps = {
        y: local_equilibrium_stretch(face_salt(snap, y), l0)
        - local_equilibrium_stretch(face_salt(first, y), l0)
        for y in (-H / 2, H / 2)
    }
    return (eps[-H / 2] - eps[H / 2]) / H


def test_local_equilibrium_swells_less_in_more_salt():
    """d lambda / d c_s of the local equilibrium over the instant solvent's: both balances have
    the same stiffness (the lambda-derivative), so the ratio is that of the drives,
    d/dc_s RT (s - 2 c_s) over d/dc_s RT (s - 2 c_far), s = sqrt(c_A^2 + 4 c_s^2):
    (4 c_s/s - 2) / (4 c_s/s) = 1 - s / (2 c_s) = -0.0078 at c_A = 0.25 mM, c_s = 1 mM."""
    l0, d = prestretch(), 1e-4
    assert local_equilibrium_stretch(1.0, l0) == pytest.approx(1.0, abs=1e-12)
    assert local_equilibrium_stretch(1.1, l0) < 1.0 < local_equilibrium_stretch(0.9, l0)
    local = (local_equilibrium_stretch(1 + d, l0) - local_equilibrium_stretch(1 - d, l0)) / (2 * d)
    instant = (free_stretch(1 + d, l0) - free_stretch(1 - d, l0)) / (2 * d)
    assert local / instant == pytest.approx(1 - math.sqrt(C_A0**2 + 4) / 2, rel=2e-7)  # 2e-8 measured


def test_darcy_strip_bends_the_way_of_the_local_equilibrium(tmp_path):
    """The strip with a permeating solvent (k = 1e-12, the bending mode's consolidation time
    h^2/(4 pi^2 k M) = 12 ms) bends towards y+, Doi's way, the other way from the instant
    solvent's. Its interior's solvent potential is the local equilibrium's,
    m = 2 RT (c_far - c_s); its curvature exceeds Doi's by the faces' Debye layers (there m
    departs from it, and Doi's drive is a cancellation 1/129 of the ions' pressure change):
    measured 10.9 x Doi's at lambda_D = h/10, 3.1 x at h/20 (levels.md)."""
    from gelfem.fem import driver

    d = strip_scene(end=0.1)
    d["mechanics"]["solvent"], d["gel"]["permeability"] = "darcy", 1e-12
    summary = driver.run(scn.parse(d), tmp_path)
    snap, first = read_xdmf(tmp_path / "fields.xdmf", None), read_xdmf(tmp_path / "fields.xdmf", 0.0)
    rows = np.genfromtxt(tmp_path / "history.csv", delimiter=",", names=True)
    l0 = prestretch()
    doi, (_, instant) = doi_curvature(snap, first, l0), linear_theory(snap, first, l0)
    kappa = summary["strip"]["curvature"] - rows["curvature_1m"][0]
    mean = summary["strip"]["mean_curvature"] - rows["mean_curvature_1m"][0]
    assert doi > 0 > instant and kappa > 0 and mean > 0
    # the faces' Debye layers add to Doi's (levels.md): measured kappa = 10.9 doi = 0.081 |instant|
    assert doi < kappa < 0.2 * abs(instant)
    at = far_half(snap) & (np.abs(snap.points[:, 1]) <= 0.3 * H)  # 2 lambda_D from the faces
    m = snap.fields["solvent potential [Pa]"][at] - first.fields["solvent potential [Pa]"][at]
    m_eq = -2 * R * T * (local_salt(snap, at) - local_salt(first, at))
    # measured 3.1 % (1.6 % at lambda_D = h/20)
    assert np.linalg.norm(m - m_eq) == pytest.approx(0, abs=0.05 * np.linalg.norm(m_eq))


def test_darcy_strip_tends_to_doi_as_the_debye_layers_thin(tmp_path):
    """At lambda_D = h/40 (permittivity_scaling / 16, the faces' cells / 4) the Darcy strip's
    curvature is Doi's local-equilibrium one: 2 w_tip/L^2 to 4.5 %, the fitted w'' to 30 %
    (measured at t = 0.1 s; 3.1 x and 2.6 x at h/20, 10.9 x and 9.6 x at h/10). Heavy."""
    from gelfem.fem import driver

    d = strip_scene(end=0.13)
    d["mechanics"]["solvent"], d["gel"]["permeability"] = "darcy", 1e-12
    d["physics"]["permittivity_scaling"] /= 16
    d["geometry"]["interface_size"] /= 4
    summary = driver.run(scn.parse(d), tmp_path)
    snap, first = read_xdmf(tmp_path / "fields.xdmf", None), read_xdmf(tmp_path / "fields.xdmf", 0.0)
    rows = np.genfromtxt(tmp_path / "history.csv", delimiter=",", names=True)
    doi = doi_curvature(snap, first, prestretch())
    mean = summary["strip"]["mean_curvature"] - rows["mean_curvature_1m"][0]
    kappa = summary["strip"]["curvature"] - rows["curvature_1m"][0]
    assert doi > 0
    assert mean == pytest.approx(doi, rel=0.1)
    assert kappa == pytest.approx(doi, rel=0.5)
