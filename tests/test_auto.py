"""model = "auto": the choices follow the estimates, the estimates are what they claim (Debye
length from its formula, measured level errors below / above them), the run records its
choice, bad `ask` input exits 2."""

import dataclasses
import json
import math

import pytest

from conftest import run_cli
from gelfem import scene as scn
from gelfem.auto import choose, estimates

PAPER_1D = {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half"}
NANO_1D = {"dim": 1, "bath": [4e-7], "gel": [2e-7], "symmetry": "half", "growth": 1.3, "bulk_size": 4e-9}
STIFF = {"shear_modulus": 1e6}  # |Q - 1| = 4e-4: a rigid gel is good to 1e-2


def auto(ask, geometry=None, **over):
    d = {"model": "auto", "ask": list(ask), "geometry": dict(geometry or {"dim": 2})}
    for k, v in over.items():
        d.setdefault(k, {}).update(v)
    return scn.parse(d)


@pytest.mark.parametrize(
    "ask,geometry,over,level",
    [
        (["equilibrium"], None, {}, "statistical"),
        (["kinetics"], None, {}, "porous-media"),  # |Q - 1| = 0.079: it swells
        (["kinetics"], None, {"gel": STIFF}, "electroneutral"),
        (["deformation"], None, {}, "porous-media"),
        (["double_layer"], None, {"gel": STIFF}, "chemo-electric"),
        (["double_layer", "kinetics"], None, {}, "chemo-electro-mechanical"),
        (["kinetics"], NANO_1D, {"gel": STIFF}, "chemo-electric"),  # Debye S/V = 0.064
        (["equilibrium"], NANO_1D, {"gel": STIFF}, "chemo-electric"),
        (["kinetics"], None, {"gel": STIFF, "auto": {"tolerance": 1e-7}}, "chemo-electro-mechanical"),
        (["kinetics"], None, {"auto": {"tolerance": 0.1}}, "electroneutral"),
    ],
)
def test_choice_follows_the_estimates(ask, geometry, over, level):
    s = auto(ask, geometry, **over)
    chosen, info = choose(s)
    assert chosen == level, info["reason"]
    assert set(info) >= {"asked", "chosen", "reason", "estimated_error", "alternatives"}
    assert info["estimated_error"] <= s.auto.tolerance
    # every cheaper level either cannot answer or is estimated above the tolerance
    for alt in info["alternatives"]:
        if alt["level"] == level:
            break
        assert not alt["answers"] or alt["estimated_error"] > s.auto.tolerance


def test_estimates_are_the_debye_fraction_and_the_swelling():
    """Debye length from its formula (eps RT / (2 F^2 I)) at the gel's ionic strength in the
    initial bath (the smallest of the scene), the closed 1:1 Donnan form, times S/V; the
    rigid-gel estimate is the plane-strain swelling Q - 1 of the stress balance written in
    closed_forms (not gelfem's swelling_ratio, which auto calls)."""
    import closed_forms as ref

    s = auto(["kinetics"], {"dim": 2, "gel": [0.005, 0.004]})
    F, R, T, eps = 96485.33212, 8.314462618, 293.0, 80 * 8.8541878128e-12
    c_minus = (math.sqrt(2.0**2 + 4 * 2.0**2) - 2.0) / 2
    strength = (c_minus + (c_minus + 2.0)) / 2
    debye = math.sqrt(eps * R * T / (2 * F**2 * strength))
    est = estimates(s)
    assert est["electroneutrality"] == pytest.approx(2 * debye * (1 / 0.005 + 1 / 0.004), rel=1e-9)
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=2)
    assert est["rigid_gel"] == pytest.approx(Q - 1, rel=4e-11)  # reached 4.0e-12 (of Q - 1 = 0.079)


@pytest.mark.parametrize(
    "geometry,surface_per_volume",
    [
        ({"dim": 3, "shape": "sphere", "gel": [0.004], "bath": [0.015] * 3, "symmetry": "eighth"}, 6 / 0.004),
        ({"dim": 2, "shape": "sphere", "gel": [0.004]}, 4 / 0.004),  # a disk
        ({"dim": 3, "shape": "cylinder", "gel": [0.004, 0.01], "bath": [0.015] * 3}, 4 / 0.004 + 2 / 0.01),
        ({"dim": 2, "shape": "strip", "gel": [0.01, 0.001], "bath": [0.02, 0.015], "symmetry": "none"}, 2200),
    ],
)
def test_the_double_layer_estimate_knows_the_gel_shape(geometry, surface_per_volume):
    """lambda S/V with the shape's own S/V (pi d^2 / (pi d^3/6) = 6/d for a sphere, 4/d a disk,
    4/d + 2/L a cylinder, 2/L + 2/t a strip), the Debye length of the gel in the initial bath
    from its formula (as above)."""
    s = auto(["kinetics"], geometry)
    F, R, T, eps = 96485.33212, 8.314462618, 293.0, 80 * 8.8541878128e-12
    c_minus = (math.sqrt(2.0**2 + 4 * 2.0**2) - 2.0) / 2
    debye = math.sqrt(eps * R * T / (2 * F**2 * (c_minus + 1.0)))
    assert estimates(s)["electroneutrality"] == pytest.approx(debye * surface_per_volume, rel=1e-9)


def test_measured_errors_against_the_estimates():
    """Paper gel (1D), ask equilibrium: the statistical level's error against the full level
    (chemo-electro-mechanical equilibrium, Debye resolved) is below its estimate. A 200 nm
    gel, ask kinetics: auto picks chemo-electric, and the electroneutral level there is off by
    more than the tolerance (measured 3.4 % in the gel-mean Na history, estimate 6.4 %)."""
    import numpy as np
    from mpi4py import MPI

    from gelfem.fem import problem as ce

    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.blocks import network as mechanics
    from gelfem.fem.forms import npp as npp_forms
    from gelfem.fem.output import probes
    from gelfem.fem.mesh import load_mesh
    from gelfem.geometry.box import smallest_debye
    import closed_forms as ref
    from test_electroneutral import chemo_electric_history, electroneutral_history, worst_relative

    s = auto(["equilibrium"], dict(PAPER_1D, growth=1.3, bulk_size=2.5e-4))
    level, info = choose(s)
    assert level == "statistical"
    full = scn.validate(dataclasses.replace(s, model="chemo-electro-mechanical"))
    lam, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, 1)  # 1D: Q = lambda (closed_forms)
    p = ce.build(full, load_mesh(full))
    ce.set_bath(p, 1.0)
    ce.donnan_guess(p, 1.0, lam)
    sol = equilibrium_solver(p)
    assert sol.solve().converged
    sol.destroy()
    dx, _, _ = npp_forms.measures(p.smesh.mesh, p.smesh.cell_tags, p.data, True, 1)
    f = mechanics.gel_forms(p, dx)
    Q = probes.integrate(f["volume"], MPI.COMM_WORLD) / probes.integrate(f["volume0"], MPI.COMM_WORLD)
    measured = abs(Q / lam - 1)  # measured 2.8e-7
    assert 0 < measured < info["estimated_error"]  # estimate 2.6e-6

    nano = auto(["kinetics"], NANO_1D, gel=STIFF)
    level, info = choose(nano)
    assert level == "chemo-electric"
    s = scn.validate(dataclasses.replace(nano, model="chemo-electric"))
    s = s.with_(geometry={"interface_size": smallest_debye(s) / 4})
    a = electroneutral_history(s, 2e-6, 1e-3, 1e-7, dt0=1e-12)
    b = chemo_electric_history(s, 2e-6, 1e-3, 1e-7, mixing=1e4, dt0=1e-12)
    err_mean_na = worst_relative(a, b, t_min=1e-10)[0]
    en_estimate = next(x for x in info["alternatives"] if x["level"] == "electroneutral")
    assert err_mean_na > nano.auto.tolerance  # measured 3.4e-2
    assert err_mean_na < en_estimate["estimated_error"]  # estimate 6.4e-2
    assert np.all(np.isfinite(a))


def test_run_records_the_choice(tmp_path):
    f = tmp_path / "a.toml"
    f.write_text('model = "auto"\nask = ["equilibrium"]\n[geometry]\ndim = 2\n')
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 0, p.stderr[-2000:]
    lines = [ln for ln in p.stdout.splitlines() if "auto chose" in ln]
    assert len(lines) == 1 and "statistical" in lines[0]
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["model"] == "statistical"
    mc = s["model_choice"]
    assert mc["asked"] == ["equilibrium"] and mc["chosen"] == "statistical"
    assert mc["estimated_error"] == pytest.approx(mc["estimates"]["electroneutrality"])
    assert [a["level"] for a in mc["alternatives"]][:2] == ["statistical", "electroneutral"]


@pytest.mark.parametrize(
    "text,match",
    [
        ('model = "auto"\nask = []\n', "ask"),
        ('model = "auto"\n', "ask"),
        ('model = "auto"\nask = ["equilibrium", "colour"]\n', "ask"),
        ('model = "statistical"\nask = ["colour"]\n', "ask"),
        ('model = "auto"\nask = "kinetics"\n', "ask"),
        ('model = "auto"\nask = ["kinetics"]\n[auto]\ntolerance = -1.0\n', "auto.tolerance"),
        (
            'model = "auto"\nask = ["equilibrium"]\n[gel]\nshear_modulus = 10.0\nfixed_charge = 1000.0\n',
            "ask",
        ),
    ],
)
def test_bad_ask_exits_2(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    p = run_cli(["check", f])
    assert p.returncode == 2, p.stdout + p.stderr
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and match in err[0]


def test_other_models_with_ask_run_as_named(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('model = "statistical"\nask = ["double_layer"]\n')
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["model"] == "statistical" and "model_choice" not in s


@pytest.mark.parametrize(
    "ask,level,kept", [(["kinetics"], "porous-media", 0.25), (["equilibrium"], "statistical", 0.0)]
)
def test_pressure_stabilisation_goes_only_to_the_porous_medium(ask, level, kept):
    """numerics.pressure_stabilisation is the porous medium's: auto keeps it there and drops it
    for a level without that P1-P1 pair (which would reject it)."""
    from gelfem.auto import resolve

    scene, info = resolve(auto(ask, numerics={"pressure_stabilisation": 0.25}))
    assert (info["chosen"], scene.model) == (level, level)
    assert scene.numerics.pressure_stabilisation == kept
