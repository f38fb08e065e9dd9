"""The bath at rest without its Debye layer (issue 33): the gel-only electroneutral level with
``bath.transport = "diffusion"`` (the bath on the mesh, electroneutral Nernst-Planck there,
the Donnan jump at the interface) against the Debye-resolved chemo-electric level of the same
scene, and against the stirred bath (a comparison principle: a bath at rest can only slow the
exchange)."""

import numpy as np
import pytest

import closed_forms as ref
import gelfem
from gelfem import scene as scn
from test_solvers import GEO_2D

UNEQUAL = [{"name": "Na", "z": 1, "D": 6.65e-8}, {"name": "Cl", "z": -1, "D": 1.015e-7}]
COLUMNS = ("gel_mean_Na_molm3", "gel_mean_Cl_molm3", "gel_centre_Na_molm3", "gel_centre_Cl_molm3")


def scene(model, end=1e4, **over):
    """The paper's 1D cut: a stiff 5 mm gel (G = 1 MPa: it barely deforms) in 15 mm of bath."""
    d = {
        "model": model,
        "geometry": {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "bulk_size": 5e-5},
        "gel": {"shear_modulus": 1e6},
        "species": UNEQUAL,
        "time": {"end": end, "tolerance": 1e-3, "dt_max": end / 20, "max_slabs": 100000},
        "output": {"png": False, "xdmf": False},
    }
    for k, v in over.items():
        d.setdefault(k, {}).update(v)
    return scn.parse(d)


def history(s, out):
    gelfem.run(s, out)
    return np.genfromtxt(out / "history.csv", delimiter=",", names=True)


def test_diffusion_bath_is_the_debye_resolved_stagnant_bath_in_1d(tmp_path):
    """Gel-mean and gel-centre ions of both species, 1 s .. 1e4 s: the electroneutral level on
    its diffusion bath against the chemo-electric level (Poisson resolved, first cell Debye/4)
    to 1e-3 (issue target; reached 6.4e-4, gel-mean Cl- at 45 s)."""
    en = history(scene("electroneutral", bath={"transport": "diffusion"}), tmp_path / "en")
    ce = history(scene("chemo-electric", geometry={"growth": 1.3}), tmp_path / "ce")
    m = en["t_s"] >= 1.0
    worst = {}
    for col in COLUMNS:
        ref = np.interp(np.log(en["t_s"][m]), np.log(ce["t_s"][1:]), ce[col][1:])
        worst[col] = float(np.abs(en[col][m] / ref - 1).max())
    print("stagnant bath, electroneutral vs chemo-electric:", worst)
    assert max(worst.values()) < 1e-3, worst
    # not trivial: the gel lost a third of its co-ions by then (Cl- 1.0 -> ~0.6 of 2 mM's)
    assert en["gel_mean_Cl_molm3"][-1] < 0.8 * en["gel_mean_Cl_molm3"][0]


def test_a_bath_at_rest_exchanges_no_faster_than_a_stirred_one(tmp_path):
    """At every time the gel's ions have moved no further towards the new bath in the
    stagnant bath than in the stirred one (the stirred bath is the stagnant one's limit of
    infinite bath diffusivity). Reached: the stagnant change is 0.52 .. 1.0 of the stirred."""
    end = 3e3
    stirred = history(scene("electroneutral", end, bath={"transport": "stirred"}), tmp_path / "stirred")
    rest = history(scene("electroneutral", end, bath={"transport": "diffusion"}), tmp_path / "rest")
    t = np.geomspace(0.1, end, 60)
    for col in ("gel_mean_Na_molm3", "gel_mean_Cl_molm3"):
        c0 = stirred[col][0]
        assert rest[col][0] == pytest.approx(c0, rel=1e-9)  # the same Donnan start
        d_stirred = np.abs(np.interp(t, stirred["t_s"], stirred[col]) - c0)
        d_rest = np.abs(np.interp(t, rest["t_s"], rest[col]) - c0)
        ratio = d_rest / d_stirred
        print(col, "stagnant / stirred change:", ratio.min(), ratio.max())
        assert np.all(ratio <= 1 + 1e-3), ratio
        assert ratio.min() < 0.9  # and the bath at rest does slow it


def test_porous_medium_in_a_bath_at_rest_is_the_full_model_with_darcy(tmp_path):
    """The paper's 1D gel (G = 10 kPa, k = 1e-14 m^4/(N s)) in its 15 mm bath at rest, to 2e4
    s (~ its consolidation time): the porous-media level on the diffusion bath (no Debye
    layer, Darcy without the electro-osmotic body force) against the chemo-electro-mechanical
    level with its Darcy solvent (Debye-resolved, electro-osmosis: beta = k RT c_A^2 / sum z^2
    D c ~ 2e-4 here), V/V0 and the gel-centre ions from 1 s, to 2e-3 (issue target; reached
    4.1e-4 and 7.3e-4). And the bath at rest swells the gel no faster than a stirred one: with
    the bath's solvent driven by Grad m alone (m = 0 through the bath) the gel drew solvent
    against the far bath's composition, not the local one: 2.4 % of its swelling by 1 s
    against 0.38 % now, faster than in the stirred bath."""
    soft = {"shear_modulus": 1e4, "permeability": 1e-14}
    end = 2e4
    pm = history(scene("porous-media", end, gel=soft, bath={"transport": "diffusion"}), tmp_path / "pm")
    darcy = {"solvent": "darcy"}
    full = history(
        scene("chemo-electro-mechanical", end, gel=soft, mechanics=darcy, geometry={"growth": 1.3}),
        tmp_path / "full",
    )
    m = pm["t_s"] >= 1.0
    worst = {}
    for col in ("swelling_ratio", "gel_centre_Na_molm3", "gel_centre_Cl_molm3"):
        ref = np.interp(np.log(pm["t_s"][m]), np.log(full["t_s"][1:]), full[col][1:])
        worst[col] = float(np.abs(pm[col][m] / ref - 1).max())
    print("porous medium, bath at rest, against the full model:", worst)
    assert max(worst.values()) < 2e-3, worst
    assert pm["swelling_ratio"][-1] > 1.03  # not trivial: most of the swelling (1D Q = 1.042)
    stirred = history(scene("porous-media", end, gel=soft, bath={"transport": "stirred"}), tmp_path / "st")
    t = np.geomspace(1e-2, end, 50)
    ratio = (np.interp(t, pm["t_s"], pm["swelling_ratio"]) - 1) / (
        np.interp(t, stirred["t_s"], stirred["swelling_ratio"]) - 1
    )
    print("swelling, bath at rest / stirred:", ratio.min(), ratio.max())
    assert np.all(ratio <= 1 + 1e-3), ratio


PERMEABILITIES = (1e-16, 1e-14, 1e-12, 1e-10, 1e-9, 5e-9, 7e-9, 1e-8)  # m^4/(N s)
SATURATED = 5e-9  # from here the electroviscous limit k / (1 + beta) ~ kappa / rho^2 holds


def test_darcy_solvent_converges_from_the_start_over_eight_decades_of_permeability(tmp_path):
    """The chemo-electro-mechanical level with its Darcy solvent (the bath's solvent at rest,
    electro-osmosis in Darcy's law) on the paper's 1D gel: Newton converges from t = 0+ for
    k = 1e-16 .. 1e-8 (k >= 1e-9 failed in the first slab without the electro-osmotic
    back-flow, k >= 7e-9 without the default unstirred layer of 1 um), and the swelling is
    what permeation gives: V/V0 rises monotonically, stays below the statistical ratio, and
    grows with k at every time up to 5e-9. Beyond, the streaming potential's back-flow
    holds the effective permeability at k / (1 + beta), beta = k F^2 c_A^2 / kappa ~ 100:
    the curves of 5e-9, 7e-9 and 1e-8 agree to 1 % of the swelling from 2 ms on (reached
    0.37 %; 2.6 % at 1 ms, within the unstirred layer's ~ layer / sqrt(D t) = 3 % then)."""
    t = np.geomspace(1e-3, 1.0, 25)
    curves = []
    for k in PERMEABILITIES:
        s = scene(
            "chemo-electro-mechanical",
            1.0,
            geometry={"growth": 1.3, "bulk_size": 2.5e-4},
            gel={"permeability": k, "shear_modulus": 1e4},
            mechanics={"solvent": "darcy"},
            time={"dt_max": 0.1},
        )
        summary = gelfem.run(s, tmp_path / f"k{k:g}")
        h = np.genfromtxt(tmp_path / f"k{k:g}" / "history.csv", delimiter=",", names=True)
        assert summary["final_time"] == pytest.approx(1.0)
        q = h["swelling_ratio"]
        assert np.all(np.diff(q) >= -1e-9 * q[:-1]), k  # monotone (to round-off)
        assert q[-1] < summary["statistical"]["swelling_ratio"]
        curves.append(np.interp(t, h["t_s"], q))
    curves = np.array(curves)
    print("V/V0 at 1 s per k:", dict(zip(PERMEABILITIES, curves[:, -1])))
    rising = curves[: PERMEABILITIES.index(SATURATED) + 1]
    assert np.all(np.diff(rising, axis=0) > 0)  # more permeable, more swollen, at every time
    top = curves[PERMEABILITIES.index(SATURATED) :] - 1
    spread = np.abs(top / top[0] - 1).max(axis=0)
    print("saturated curves, spread relative to V/V0 - 1 at 5e-9, per time:", spread)
    assert spread[0] < 0.1 and spread[t >= 2e-3].max() < 1e-2


def test_darcy_solvent_converges_from_the_start_on_the_2d_quarter_gel(tmp_path):
    """The paper's 2D quarter gel in its bath at rest (chemo-electro-mechanical, Darcy solvent
    with electro-osmosis, Debye layer resolved, the default unstirred layer of 1 um): Newton
    converges from t = 0+ to 10 ms for k = 1e-16, 1e-12, 5e-9 and 1e-8 m^4/(N s), and the
    early swelling is permeation's: V/V0 rises monotonically from 1, stays below the
    statistical ratio and is larger for the more permeable gel up to the electroviscous
    limit (measured at 10 ms: V/V0 - 1 = 4.8e-8, 2.1e-4, 1.56e-3 and 1.54e-3: the last two
    agree to 1.7 %, the slab control's tolerance is 1e-2). Without the unstirred layer 5e-9
    failed in its first slab. 10 min on one core, 1e-8 most of it."""
    ends = []
    for k in (1e-16, 1e-12, 5e-9, 1e-8):
        s = scn.parse(
            {
                "model": "chemo-electro-mechanical",
                "geometry": dict(GEO_2D),  # the paper's quarter, Debye-resolved, coarse
                "gel": {"permeability": k, "shear_modulus": 1e4},
                "mechanics": {"solvent": "darcy"},
                "time": {"end": 0.01, "tolerance": 1e-2, "dt_max": 0.0025},
                "output": {"png": False, "xdmf": False},
            }
        )
        summary = gelfem.run(s, tmp_path / f"k{k:g}")
        h = np.genfromtxt(tmp_path / f"k{k:g}" / "history.csv", delimiter=",", names=True)
        assert summary["final_time"] == pytest.approx(0.01)
        assert summary["mesh"]["h_min_over_debye"] < 0.3  # the double layer resolved
        q = h["swelling_ratio"]
        assert np.all(np.diff(q) >= -1e-9 * q[:-1]), k  # monotone (to round-off)
        assert 1.0 < q[-1] < summary["statistical"]["swelling_ratio"]
        ends.append(q[-1])
    print("2D quarter, V/V0 - 1 at 10 ms per k:", [e - 1 for e in ends])
    assert ends[1] - 1 > 10 * (ends[0] - 1)  # permeation sets the pace
    assert ends[2] - 1 > 5 * (ends[1] - 1)
    assert (ends[3] - 1) / (ends[2] - 1) == pytest.approx(1.0, abs=0.05)  # saturated


@pytest.mark.mpi
def test_diffusion_bath_serial_equals_two_ranks(tmp_path):
    """The 2D quarter gel in its bath at rest: one rank and two give the same run (the gel's
    centre and mean to 1e-8, the same slabs), while the exchange is under way."""
    from conftest import summaries_serial_and_two_ranks

    d = {
        "model": "electroneutral",
        "geometry": {"dim": 2, "bath": [0.015, 0.015], "gel": [0.005, 0.005], "bulk_size": 5e-4},
        "bath": {"transport": "diffusion"},
        "time": {"end": 20.0},
        "output": {"png": False, "xdmf": False},
    }
    a, b = summaries_serial_and_two_ranks(tmp_path, d, "rest")
    assert a["steps"] == b["steps"]
    for k in ("Na", "Cl"):
        assert a["gel_center"][k] == pytest.approx(b["gel_center"][k], rel=1e-8)
        assert a["gel_mean"][k] == pytest.approx(b["gel_mean"][k], rel=1e-8)
    assert a["gel_mean"]["Cl"] < 0.97 * ref.donnan_1to1(2.0, 2.0)["c_minus"]  # the co-ions leave


def test_unstirred_layer_default_and_shape_distance():
    """The default unstirred layer is 1 um where the double layer is resolved and the solvent
    permeates, 0 elsewhere (a set value wins); the built-in shapes' distance, against points
    placed by hand (a box: its faces' normal distance; a disk, a sphere, a cylinder)."""
    from gelfem import levels
    from gelfem.fem import problem as pr

    def layer(model, **over):
        s = scene(model, **over)
        return pr.unstirred_layer(s, levels.compose(s))

    assert layer("chemo-electro-mechanical", mechanics={"solvent": "darcy"}) == 1e-6
    assert layer("chemo-electro-mechanical") == 0.0  # the instant solvent
    assert layer("chemo-electric") == 0.0
    assert layer("electroneutral", bath={"transport": "diffusion"}) == 0.0
    assert layer("chemo-electric", bath={"unstirred_layer": 2e-5}) == 2e-5
    box = pr._shape_distance(
        "box", 2, (0.004, 0.002), np.array([[0.003, 0.0], [0.0, -0.0015], [0.0025, 0.0012]])
    )
    assert box == pytest.approx([1e-3, 5e-4, 5e-4])
    disk = pr._shape_distance("sphere", 2, (0.004,), np.array([[0.003, 0.004], [0.0, 0.0021]]))
    assert disk == pytest.approx([3e-3, 1e-4])
    ball = pr._shape_distance("sphere", 3, (0.004,), np.array([[0.002, 0.002, 0.001]]))
    assert ball == pytest.approx([1e-3])
    cyl = pr._shape_distance("cylinder", 3, (0.004, 0.01), np.array([[0.0, 0.003, 0.0], [0.0, 0.0, 0.0052]]))
    assert cyl == pytest.approx([1e-3, 2e-4])
    with pytest.raises(scn.SceneError, match="bath.unstirred_layer"):
        scene("chemo-electric", bath={"unstirred_layer": -1e-6})
