"""The registry and the one summary builder: every registered level, run through
``gelfem.run`` on a small scene, gives the fixed keys and the four timings, and its gel
centre holds the physics of that scene (closed_forms)."""

import pytest

import closed_forms as ref
import gelfem
from conftest import ROOT
from gelfem import levels
from gelfem import scene as scn
from gelfem.summary import FIXED_KEYS, TIMING_KEYS

DEMOS = ROOT / "demos"
ONE_D = {"geometry.growth": 1.3, "geometry.bulk_size": 2.5e-4, "time.end": 1.0, "output.png": False}
# a small scene per level (a new level adds its own here)
SCENES = {
    "statistical": (DEMOS / "statistical.toml", {}),
    "chemo-electric": (DEMOS / "fixed_domain_1d.toml", ONE_D),
    "chemo-electro-mechanical": (
        DEMOS / "fixed_domain_1d.toml",
        {**ONE_D, "model": "chemo-electro-mechanical"},
    ),
    "discrete-element": (DEMOS / "fiber.toml", {"discrete.chem_steps": 4, "output.png": False}),
    "electroneutral": (DEMOS / "fixed_domain_1d.toml", {**ONE_D, "model": "electroneutral"}),
    "porous-media": (DEMOS / "fixed_domain_1d.toml", {**ONE_D, "model": "porous-media"}),
    "auto": (DEMOS / "auto.toml", {}),
}
INITIAL = ref.donnan_1to1(2.0, 2.0)  # the paper's gel in its initial bath (2 mM, c_A0 = 2 mM)


def _centre(s):
    return [s["gel_center"]["Na"], s["gel_center"]["Cl"]]


def _equilibrium(dim, tol):
    """Swollen to the statistical state: Q and the Donnan ions of c_A0 / Q at the centre."""

    def check(s):
        Q = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim)[0]
        d = ref.donnan_1to1(1.0, 2.0 / Q)
        assert s["swelling_ratio"] == pytest.approx(Q, rel=tol)
        assert _centre(s) == pytest.approx([d["c_plus"], d["c_minus"]], rel=tol)

    return check


def _untouched(tol):
    """1 s of the 1D paper case: the ions have diffused sqrt(D t) = 0.3 mm of the 2.5 mm to
    the centre (erfc(3.95) = 2e-8): the centre is still the initial Donnan state."""

    def check(s):
        assert _centre(s) == pytest.approx([INITIAL["c_plus"], INITIAL["c_minus"]], rel=tol)

    return check


def _consolidating(s):
    """1 s of the porous-media level: the centre's ions have not moved (measured 7.5e-5: the
    P1-P1 pressure of the unresolved consolidation layer, 14 um in 0.25 mm cells, wiggles;
    see test_porous_media's stabilisation test), and the gel has swollen by Terzaghi's early
    degree 2 sqrt(T/pi) of the 1D statistical swelling, c_v = k M_eff (measured 1.10x it, the
    same unresolved layer)."""
    assert _centre(s) == pytest.approx([INITIAL["c_plus"], INITIAL["c_minus"]], rel=3e-4)
    l0 = ref.prestretch(INITIAL["pressure"])
    M = ref.constrained_modulus(l0) + ref.donnan_modulus(1.0, 2.0)
    U = ref.terzaghi_degree(1e-14 * M * 1.0 / 0.0025**2)
    early = U * (ref.swelling("NaCl", 2.0, 1.0, 2.0, 1)[0] - 1)
    assert s["swelling_ratio"] - 1 == pytest.approx(early, rel=0.3)


def _trapped(s):
    """1 s of the instant model: the centre's ions and fixed charge are still the initial
    amounts, diluted by the jump of the trapped ions (closed_forms.trapped_swelling, 1D:
    1.1916); measured 3.6e-8."""
    J = ref.trapped_swelling(2.0, 1.0, 2.0, 1)
    assert s["gel_center_fixed_charge"] == pytest.approx(2.0 / J, rel=3e-7)
    assert _centre(s) == pytest.approx([INITIAL["c_plus"] / J, INITIAL["c_minus"] / J], rel=3e-7)


def _lagging_de(s):
    """4 chemical steps of 250 s to 1000 s: the bound charge is conserved and every particle
    electroneutral (round-off); the swelling ratio is the statistical one up to the staggered
    coupling's lag of such long steps (measured 2.0 %; 8e-4 with 20 coupling passes, at 5x
    the cost; test_de checks the converged DE to 5e-6)."""
    assert s["fixed_charge_moles_change"] < 1e-12 and s["electroneutrality"] < 1e-12
    assert s["swelling_ratio"] == pytest.approx(ref.swelling("NaCl", 2.0, 1.0, 2.0, 2)[0], rel=3e-2)


# what each level's small scene must show (a new level adds its own here); measured
# 1.9e-14 (statistical), 2.9e-13 (auto), 1.6e-7 (chemo-electric), 2.7e-6 (electroneutral)
PHYSICS = {
    "statistical": _equilibrium(3, 2e-13),
    "auto": _equilibrium(2, 2e-12),  # ask equilibrium: the statistical level, plane strain
    "chemo-electric": _untouched(1e-6),
    "electroneutral": _untouched(1e-5),
    "porous-media": _consolidating,
    "chemo-electro-mechanical": _trapped,
    "discrete-element": _lagging_de,
}


@pytest.mark.parametrize("name", levels.names())
def test_every_level_gives_the_fixed_keys(name):
    assert name in SCENES, f"add a small scene for level {name!r} to SCENES"
    assert name in PHYSICS, f"add the physical check of level {name!r}'s scene to PHYSICS"
    path, over = SCENES[name]
    s = gelfem.run(path, overrides=over)
    assert set(FIXED_KEYS) <= set(s), set(FIXED_KEYS) - set(s)
    assert s["model"] == name or s["model_choice"]["chosen"] == s["model"]
    assert set(s["timings"]) == set(TIMING_KEYS)
    assert all(v >= 0.0 for v in s["timings"].values())
    assert sum(s["timings"].values()) <= s["wall_time"] * 1.01
    assert s["gel_center"] and s["swelling_ratio"] is None or s["swelling_ratio"] > 0
    # every scene here solves directly (LU) or has no linear solver: no Krylov iterations
    assert s["linear_iterations_mean"] is None and s["linear_iterations_max"] is None
    # peak resident memory in bytes: more than the interpreter with numpy (> 10 MB)
    assert s["memory_peak"]["max"] >= s["memory_peak"]["rank0"] > 1e7
    PHYSICS[name](s)
    # the gel centre is electroneutral: Na+ - Cl- = its fixed charge (2 mM on a fixed domain;
    # the porous-media summary gives no local fixed charge)
    keys = ("gel_center_fixed_charge", "fixed_charge_center", "fixed_charge")
    fixed = next((s[k] for k in keys if s.get(k) is not None), 2.0 if s["swelling_ratio"] is None else None)
    if fixed is not None:
        assert s["gel_center"]["Na"] - s["gel_center"]["Cl"] == pytest.approx(fixed, rel=1e-9)


def test_unknown_model_and_coupling_are_named():
    with pytest.raises(scn.SceneError, match="model: 'gel-goo' is not known; allowed: statistical"):
        scn.parse({"model": "gel-goo"})
    with pytest.raises(scn.SceneError, match="numerics.coupling"):
        scn.parse({"model": "chemo-electro-mechanical", "numerics": {"coupling": "staggered"}})


def test_level_blocks_compose_the_layout():
    s = scn.load(DEMOS / "swelling.toml")
    lv = levels.get(s.model)
    fields = [f.name for b in lv.blocks for f in b.fields(s)]
    assert fields == ["ion_Na", "ion_Cl", "phi", "d"]
    assert lv.block("poisson").sets_potential and lv.block("electroneutrality") is None
