"""A new level from outside the package, through the registry alone (no file in gelfem/
edited): pure diffusion of one species (no potential, no fixed charge), the IonTransport
block by itself. Checked against the series solution of diffusion into a slab, exact
conservation in a closed domain, and the summary's fixed keys through ``gelfem.run``."""

import math

import numpy as np
import pytest

import gelfem
from gelfem import levels
from gelfem import scene as scn
from gelfem.fem.blocks.ions import IonTransport
from gelfem.summary import FIXED_KEYS

TOY = levels.Level(
    "toy-diffusion", "gel+bath", (IonTransport(),), description="one species diffusing, no potential"
)
D = 1e-7  # m^2/s
HALF = 0.0025  # m, half the gel


@pytest.fixture(autouse=True)
def toy_level():
    levels.register(TOY, replace=True)
    yield
    levels.unregister(TOY.name)


def toy_scene(**over):
    base = {
        "model": TOY.name,
        "geometry": {
            "dim": 1,
            "bath": [0.015],
            "gel": [2 * HALF],
            "symmetry": "half",
            "growth": 1.3,
            "bulk_size": 2.5e-4,
        },
        "gel": {"fixed_charge": 0.0},
        "bath": {"salt_initial": 2.0, "salt": 1.0},
        "species": [{"name": "X", "z": 1, "D": D}],
        "time": {"end": 400.0, "scheme": "dG1", "tolerance": 1e-3, "dt_max": 10.0},
        "output": {"xdmf": False, "png": False},
    }
    for k, v in over.items():
        base.setdefault(k, {}).update(v)
    return scn.parse(base)


def _series(t, terms=200):
    """Mean of a slab |x| < a with c = 0 on its faces and c = 1 at t = 0."""
    n = np.arange(terms)
    k = (2 * n + 1) * math.pi / (2 * HALF)
    return float(np.sum(8 / ((2 * n + 1) ** 2 * math.pi**2) * np.exp(-(k**2) * D * t)))


def test_toy_level_is_registered_and_validated():
    assert TOY.name in levels.names()
    s = toy_scene()
    assert s.model == TOY.name and len(s.species) == 1  # no cation/anion rule here
    with pytest.raises(scn.SceneError, match="numerics.coupling"):
        toy_scene(numerics={"coupling": "staggered"})


def test_toy_level_diffuses_like_the_slab_series():
    """Well-mixed bath (diffusivity x 1e3 there): the gel mean follows plain diffusion into
    a slab whose faces hold the new bath value."""
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march
    from gelfem.fem.output import probes
    from gelfem.fem.mesh import load_mesh

    s = toy_scene()
    p = ce.build(s, load_mesh(s), bath_mixing=1e3)
    assert p.layout.names == ("ion_X",) and "phi" not in p.layout
    forms = probes.gel_forms(p)
    ce.set_bath(p, 2.0)
    ce.donnan_guess(p, 2.0)  # uncharged level: the bath value everywhere
    ce.set_bath(p, 1.0)
    ce.exchange_bath(p, 2.0, 1.0)
    worst, seen = 0.0, 0
    for st in march(p, 400.0, 1e-3, 10.0, 1e-3, 400):
        if st.t < 5.0:
            continue
        exact = 1.0 + (2.0 - 1.0) * _series(st.t)
        worst = max(worst, abs(probes.gel_average(p, forms)[0] - exact))
        seen += 1
    assert seen > 10
    assert worst < 1e-2 * (2.0 - 1.0)


def test_toy_level_conserves_in_a_closed_domain():
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march
    from gelfem.fem.output import probes
    from gelfem.fem.mesh import load_mesh

    s = toy_scene()
    p = ce.build(s, load_mesh(s), closed=True)
    ce.donnan_guess(p, 2.0)
    ce.exchange_bath(p, 2.0, 1.0)
    forms = probes.gel_forms(p)
    before, gel_before = probes.totals(p, forms)[0], probes.gel_average(p, forms)[0]
    for _ in march(p, 50.0, 1e-3, 10.0, 2e-3, 200):
        pass
    assert probes.totals(p, forms)[0] == pytest.approx(before, rel=1e-10)
    assert gel_before - probes.gel_average(p, forms)[0] > 0.05  # it did move


# dG0: the slab space has a single component too (a scalar space on dolfinx >= 0.7, see
# compat.fields_element); its first-order step control needs a looser tolerance to get there
@pytest.mark.parametrize(("scheme", "tolerance"), [("dG0", 0.02), ("dG1", 1e-3)])
def test_toy_level_runs_through_the_api(scheme, tolerance):
    over = {"time.end": 3000.0, "time.dt_max": 400.0, "time.scheme": scheme, "time.tolerance": tolerance}
    s = gelfem.run(toy_scene(), overrides=over)
    assert set(FIXED_KEYS) <= set(s)
    assert s["model"] == TOY.name and s["donnan_potential"] is None
    assert s["gel_center"]["X"] == pytest.approx(1.0, rel=1e-4)  # the new bath, steady
    assert s["steps"] > 5 and s["newton_iterations"] > 0


# ---------------------------------------------------------------- a gel-only level
def test_gel_only_network_level_swells_to_the_statistical_ratio():
    """The electroneutral gel with its network and an instant solvent (tests/toy_gel_network.py,
    registered from outside): the trapped ions swell it at t = 0+ beyond the equilibrium (the
    instant model's overshoot), then it settles at the statistical ratio of the stress
    balance written in tests/swelling_reference.py, with the Donnan ions of the diluted
    charge at its centre."""
    import swelling_reference as ref
    from toy_gel_network import GEL_NETWORK

    levels.register(GEL_NETWORK, replace=True)
    try:
        s = scn.parse(
            {
                "model": GEL_NETWORK.name,
                "geometry": {
                    "dim": 1,
                    "gel": [2 * HALF],
                    "bath": [0.015],
                    "symmetry": "half",
                    "bulk_size": 1e-4,
                },
                "time": {"end": 1e5, "dt_max": 2e4, "tolerance": 1e-3},
                "output": {"xdmf": False, "png": False},
            }
        )
        out = gelfem.run(s)
    finally:
        levels.unregister(GEL_NETWORK.name)
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, 1)
    assert out["model"] == GEL_NETWORK.name and out["final_time"] == pytest.approx(1e5)
    assert out["swelling_ratio"] == pytest.approx(Q, rel=1e-12)  # measured 1.2e-13
    assert out["swelling_ratio_max"] > out["swelling_ratio"] + 0.1  # trapped ions at t = 0+: 1.189
    c_gel, _ = ref.donnan("NaCl", 1.0, 2.0 / Q)
    assert [out["gel_center"]["Na"], out["gel_center"]["Cl"]] == pytest.approx(c_gel, rel=2e-12)  # 2.2e-13
    assert out["fixed_charge_change"] < 1e-14  # measured 3.5e-16
