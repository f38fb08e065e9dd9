"""The registry and the one summary builder: every registered level, run through
``gelfem.run`` on a small scene, gives the fixed keys and the four timings."""

import pytest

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


def test_registry_reads_without_dolfinx():
    import subprocess
    import sys

    code = (
        "import sys; from gelfem import levels, scene; "
        "print(','.join(levels.names())); "
        "scene.load(sys.argv[1]); print('dolfinx' in sys.modules, 'ufl' in sys.modules)"
    )
    p = subprocess.run(
        [sys.executable, "-c", code, str(DEMOS / "fixed_domain_1d.toml")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stderr
    names, loaded = p.stdout.splitlines()
    assert set(SCENES) <= set(names.split(","))
    assert loaded == "False False"


@pytest.mark.parametrize("name", levels.names())
def test_every_level_gives_the_fixed_keys(name):
    assert name in SCENES, f"add a small scene for level {name!r} to SCENES"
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
