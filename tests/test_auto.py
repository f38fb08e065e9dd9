"""model = "auto": the choices (levels and settings) follow the estimates, the estimates are
what they claim (the Debye length and the equilibrium swelling from closed forms; calibration
rows of demos/benchmark_auto.py: each cheaper level's difference from the full model measured
by running both), every omission has an estimate, ``auto.verify`` runs the next level up and
warns, the run records its choice, bad `ask` input exits 2."""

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


DIFFUSION = {"bath.transport": "diffusion"}


@pytest.mark.parametrize(
    "ask,geometry,over,level,settings",
    [
        (["equilibrium"], None, {}, "statistical", {}),
        # the trapped ions swell the gel early (Q_t - 1 = 0.34): a rigid gel misses 3.6 %
        (["kinetics"], None, {}, "porous-media", DIFFUSION),
        (["kinetics"], None, {"gel": STIFF}, "electroneutral", DIFFUSION),  # a stirred bath: 0.6
        (["deformation"], None, {}, "porous-media", DIFFUSION),
        (["double_layer"], None, {"gel": STIFF}, "chemo-electric", {}),
        (["double_layer", "kinetics"], None, {}, "chemo-electro-mechanical", {"mechanics.solvent": "darcy"}),
        # an equilibrium question: the instant solvent is exact there
        (["double_layer"], PAPER_1D, {}, "chemo-electro-mechanical", {"mechanics.solvent": "instant"}),
        (["kinetics"], NANO_1D, {"gel": STIFF}, "chemo-electric", {}),  # Debye S/V = 0.064
        (["equilibrium"], NANO_1D, {"gel": STIFF}, "chemo-electric", {}),
        # only the Maxwell stress (2.2e-8) is left out
        (["kinetics"], None, {"gel": STIFF, "auto": {"tolerance": 1e-7}}, "chemo-electro-mechanical", {}),
        (["kinetics"], None, {"auto": {"tolerance": 0.1}}, "electroneutral", DIFFUSION),
        (
            ["kinetics"],
            None,
            {"bath": {"transport": "stirred"}},
            "porous-media",
            {"bath.transport": "stirred"},
        ),
    ],
)
def test_choice_follows_the_estimates(ask, geometry, over, level, settings):
    s = auto(ask, geometry, **over)
    chosen, info = choose(s)
    assert chosen == level, info["reason"]
    assert set(info) >= {"asked", "times", "chosen", "settings", "reason", "estimated_error", "alternatives"}
    assert info["estimated_error"] <= s.auto.tolerance
    decided = {k: v["value"] for k, v in info["settings"].items()}
    assert decided.items() >= settings.items()
    assert {"time.scheme", "time.tolerance"} <= set(decided)
    assert all(v["why"] for v in info["settings"].values())
    # every cheaper candidate either cannot answer or is estimated above the tolerance
    for alt in info["alternatives"]:
        if alt["level"] == level and all(decided.get(k) == v for k, v in alt["settings"].items()):
            break
        assert not alt["answers"] or alt["estimated_error"] > s.auto.tolerance


QUARTER = {"dim": 2, "symmetry": "quarter"}


@pytest.mark.parametrize(
    "kind,level,refused",
    [
        # the stagnant porous-media rung takes reversible electrodes (not in a stirred bath)
        ("reversible", "porous-media", {("porous-media", "stirred"): "bath.transport: 'stirred'"}),
        # a blocking electrode needs its double layer: the Debye-resolved deforming level
        (
            "blocking",
            "chemo-electro-mechanical",
            {("porous-media", "diffusion"): 'electrodes[0].kind: "blocking" needs the double layer'},
        ),
    ],
)
def test_actuation_is_the_cheapest_deforming_level_taking_the_electrodes(kind, level, refused):
    electrode = {"boundary": "x+", "kind": kind, "amplitude": 0.1}
    s = scn.parse({"model": "auto", "ask": ["actuation"], "geometry": QUARTER, "electrodes": [electrode]})
    chosen, info = choose(s)
    assert chosen == level, info["reason"]
    assert f"it takes the scene's {kind} electrodes" in info["reason"]
    assert ("needs its double layer" in info["reason"]) == (kind == "blocking")
    if level == "porous-media":
        assert info["settings"]["bath.transport"]["value"] == "diffusion"
        assert (
            "stirred: bath.transport: 'stirred' cannot take electrodes"
            in info["settings"]["bath.transport"]["why"]
        )
        for omitted in ("electroneutrality", "electro_osmosis", "maxwell_stress"):
            assert f"{omitted} (estimated" in info["reason"]
    for alt in info["alternatives"]:
        key = (alt["level"], alt["settings"].get("bath.transport"))
        if key in refused:
            assert alt["not_applicable"].startswith(refused[key])
        if alt["level"] in ("statistical", "electroneutral", "chemo-electric"):  # rigid: no actuation
            assert not alt["answers"]


def test_a_tolerance_below_every_omission_is_refused():
    """Every level leaves something out (the Maxwell stress, 2.2e-8 here, at least): a
    tolerance below it is met by none, and auto says so instead of reporting 0."""
    with pytest.raises(scn.SceneError, match="cannot be answered"):
        choose(auto(["kinetics"], None, gel=STIFF, auto={"tolerance": 1e-9}))


def test_every_omission_has_an_estimate_and_none_is_zero_where_it_acts():
    """Each name a level or one of its settings leaves out is an estimate; on a scene that has
    all of it (a soft gel, k = 1e-12, asked at 1 s and 100 s, in a bath at rest) no candidate
    that omits something reports 0."""
    from gelfem import levels
    from gelfem.auto import candidates

    s = auto(["kinetics", "deformation"], PAPER_1D, gel={"permeability": 1e-12}, auto={"times": [1.0, 100.0]})
    est = estimates(s)
    for lv in levels.levels().values():
        named = set(lv.leaves_out) | {
            k for opt in lv.options.values() for v in opt.values() for k in v.leaves_out
        }
        assert named <= set(est), lv.name
    for cand in candidates(s):
        if cand.level.name != "statistical":  # its omissions are the double layer's (> 0)
            assert cand.leaves_out and all(est[k] > 0 for k in cand.leaves_out), cand.label
    assert est["homogeneous_state"] == 0.0  # a free gel swells homogeneously: nothing omitted


def test_estimates_are_the_debye_fraction_and_the_swelling():
    """Debye length from its formula (eps RT / (2 F^2 I)) at the gel's ionic strength in the
    initial bath (the smallest of the scene), the closed 1:1 Donnan form, times S/V; the
    rigid-gel estimate of an equilibrium question (the asked times ignored) is the plane-strain
    swelling Q - 1 of the stress balance written in closed_forms (not gelfem's swelling_ratio,
    which auto calls)."""
    import closed_forms as ref

    s = auto(["equilibrium"], {"dim": 2, "gel": [0.005, 0.004]}, auto={"times": [1.0]})  # times ignored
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
    # the double layer, the Maxwell stress in it; a free gel is homogeneous (0)
    est = mc["estimates"]
    assert mc["estimated_error"] == pytest.approx(est["electroneutrality"] + est["maxwell_stress"])
    assert est["homogeneous_state"] == 0.0 and mc["times"] == []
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
        ('model = "auto"\nask = ["kinetics"]\n[auto]\ntimes = [-1.0]\n', "auto.times"),
        ('model = "auto"\nask = ["kinetics"]\n[auto]\ntimes = 10.0\n', "auto.times"),
        ('model = "auto"\nask = ["kinetics"]\n[auto]\nverify = 1\n', "auto.verify"),
        (
            'model = "auto"\nask = ["equilibrium"]\n[gel]\nshear_modulus = 10.0\nfixed_charge = 1000.0\n',
            "ask",
        ),
        ('model = "auto"\nask = ["actuation"]\n', "ask: actuation is the deformation under [[electrodes]]"),
        (  # a stirred bath: no level takes electrodes in it
            'model = "auto"\nask = ["kinetics"]\n[geometry]\ndim = 2\nsymmetry = "quarter"\n[bath]\n'
            'transport = "stirred"\n[[electrodes]]\nboundary = "x+"\nkind = "reversible"\n',
            "ask: no level that takes the scene's electrodes answers kinetics (the cheapest that answers it: "
            "bath.transport: 'stirred' cannot take electrodes",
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


def _benchmark():
    import importlib.util

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location("benchmark_auto", ROOT / "demos" / "benchmark_auto.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_calibration_rows_and_the_two_scenes_of_the_issue(tmp_path):
    """Nine rows of the calibration (demos/benchmark_auto.py): the stiff 5 mm gel asked for
    its kinetics at 100 s and 300 s in its bath at rest (six cheaper candidates), and the
    paper's gel (G = 10 kPa, k = 1e-14) asked for kinetics and deformation at 1 .. 300 s
    (three). Each cheaper candidate's difference from the full model (chemo-electro-mechanical,
    Darcy, the bath at rest) is measured by running both on the same mesh (the full model's
    surface cells); every estimate is within [1/3, 30] of it (measured 2026-12-25: ratios
    0.99 .. 6.2; the porous medium on the diffusion bath 0.99 and 3.9, which on its own
    coarser surface cells measured the meshes' 2.3e-3 instead of the omission's 3.2e-4).
    The choice of auto for both scenes of the issue is within the tolerance of the full model:
    the electroneutral level on the diffusion bath (measured 1.8e-4; the stirred bath it
    rejected: 40 %), and the full model itself with its Darcy solvent, where the instant
    solvent it rejected is off by 18 % (measured)."""
    bench = _benchmark()
    rows = bench.measure("stiff_5mm_kinetics", tmp_path / "stiff") + bench.measure(
        "paper_k1e-14", tmp_path / "paper"
    )
    for r in rows:
        print(f"{r['scene']} {r['level']}: {r['estimate']:.2e} / {r['measured']:.2e}, floor {r['floor']:.1e}")
    verdicts = [bench.verdict(r) for r in rows]
    assert verdicts == ["in"] * 9, list(zip(verdicts, rows))
    assert all(r["floor"] < 0.05 * r["measured"] for r in rows)  # the meshes' share: at most 4.7e-3 of it
    row = {(r["scene"], r["level"]): r for r in rows}

    stiff = bench.scene_of("stiff_5mm_kinetics")
    level, info = choose(stiff)
    assert (level, info["settings"]["bath.transport"]["value"]) == ("electroneutral", "diffusion")
    assert (
        row["stiff_5mm_kinetics", "electroneutral (transport diffusion)"]["measured"] < stiff.auto.tolerance
    )
    assert (
        row["stiff_5mm_kinetics", "electroneutral (transport stirred)"]["measured"] > 0.3
    )  # the issue's 38 %

    paper = bench.scene_of("paper_k1e-14")
    paper = dataclasses.replace(paper, ask=("double_layer", "kinetics", "deformation"))
    level, info = choose(paper)
    assert (level, info["settings"]["mechanics.solvent"]["value"]) == ("chemo-electro-mechanical", "darcy")
    instant = row["paper_k1e-14", "chemo-electro-mechanical (solvent instant)"]
    assert instant["measured"] > 0.1


def verify_scene(**over):
    d = {
        "model": "auto",
        "ask": ["kinetics"],
        "geometry": dict(PAPER_1D, growth=1.3, bulk_size=1.25e-4),
        "gel": dict(STIFF),
        "auto": {"times": [100.0, 300.0], "verify": True},
        "time": {"end": 300.0, "tolerance": 1e-3},
        "output": {"png": False, "xdmf": False},
    }
    for k, v in over.items():
        if isinstance(v, dict):
            d[k].update(v)
        else:
            d[k] = v
    return scn.parse(d)


def test_verify_runs_the_next_level_up(tmp_path):
    """auto.verify on two scenes: the stiff gel's kinetics (auto: electroneutral on the
    diffusion bath; verified by the porous medium on that bath, both on one coarse mesh:
    measured 2.4e-4, its estimate 1.1e-3) and the paper gel's equilibrium (auto: the
    statistical theory; verified by the chemo-electro-mechanical level to its steady state,
    coarse: measured 3.7e-6, estimate 3.6e-6). Both within the tolerance: no warning. The
    cost of verifying, against the chosen run, is reported (both coarse runs: measured 0.75x
    the electroneutral run, 32x the statistical theory's 0.03 s)."""
    import gelfem

    s = gelfem.run(verify_scene(), tmp_path / "kinetics")
    mc = s["model_choice"]
    assert s["model"] == "electroneutral"
    v = mc["verify"]
    print("kinetics verify:", v)
    assert v["level"] == "porous-media (transport diffusion)" and v["compared"] == "at the asked times"
    assert 0 < mc["verified_error"] < 1e-2 and "warning" not in v
    assert v["wall_s"] > 0 and v["cost_ratio"] > 0
    saved = json.loads((tmp_path / "kinetics" / "summary.json").read_text())
    assert saved["model_choice"]["verified_error"] == pytest.approx(mc["verified_error"])

    eq = gelfem.run(verify_scene(ask=["equilibrium"], gel={"shear_modulus": 1e4}), tmp_path / "eq")
    v = eq["model_choice"]["verify"]
    print("equilibrium verify:", v)
    assert eq["model"] == "statistical" and v["level"].startswith("chemo-electro-mechanical")
    assert v["compared"] == "at the end" and 0 < v["verified_error"] < 1e-4


def test_verify_warns_and_exits_0_naming_the_level(tmp_path):
    """The paper gel at k = 1e-10 (kinetics and deformation at 0.1, 1, 10 s, auto.tolerance
    0.1): auto chooses the porous medium on the diffusion bath, estimated 6.4e-2 (electro-
    osmosis, k RT c_A^2 / sum z^2 D c); the next level up, the full model with the Darcy
    solvent, on the same coarse mesh, differs from it by more than the tolerance (the
    calibration measures 0.13 for this pair on matched meshes: electro-osmosis is underestimated
    2x here, inside the band): verify warns, names the full model, and the run exits 0."""
    f = tmp_path / "s.toml"
    f.write_text(
        'model = "auto"\nask = ["kinetics", "deformation"]\n[geometry]\ndim = 1\nbath = [0.015]\n'
        'gel = [0.005]\nsymmetry = "half"\ngrowth = 1.3\nbulk_size = 2e-4\n'
        "[gel]\nshear_modulus = 1e4\npermeability = 1e-10\n"
        "[auto]\ntolerance = 0.1\ntimes = [0.1, 1.0, 10.0]\nverify = true\n"
        "[time]\nend = 10.0\ndt_initial = 1e-3\ndt_max = 0.5\ntolerance = 1e-3\n"
        "[output]\npng = false\nxdmf = false\n"
    )
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    mc = s["model_choice"]
    print("verify:", mc["verify"], "estimated", mc["estimated_error"])
    assert s["model"] == "porous-media" and mc["estimated_error"] < 0.1
    assert 0.1 < mc["verified_error"] < 0.3
    assert "auto verify" in p.stderr and "chemo-electro-mechanical" in mc["verify"]["warning"]
    assert any("auto verify" in w for w in s["warnings"])


def test_the_2um_gel_in_a_stirred_bath_runs_from_its_first_slab(tmp_path):
    """The calibration's one failed row before: the porous medium in a stirred bath on the
    2 um gel (G = 100 kPa) from 1e-7 s slabs. With the stops the runner advised for slabs below
    1 us (newton_atol 1e-14) Newton stalled at its residual's round-off floor (~1e-11, measured)
    and the run stopped at 3e-7 s. The runner now asks them only of a level that resolves the
    double layer, warns where they are set on one that does not, and with the defaults the run
    reaches the swelling equilibrium: V/V0 of the 1D stress balance written in closed_forms
    (reached 3.9e-14 relative, 2026-12-25; 6 s)."""
    import closed_forms as ref
    from gelfem import auto as auto_module
    from gelfem.fem.driver import tolerance_warning

    bench = _benchmark()
    base = bench.scene_of("gel_2um", **{"time.end": 3e-2, "time.dt_max": 3e-3})
    rows, _ = auto_module._ranked(base)
    porous, full = (next(c for c, *_ in rows if c.label == label) for label in bench_labels())
    scene = auto_module._as(base, porous)
    assert scene.time.dt_initial == pytest.approx(1e-7) and tolerance_warning(scene) is None
    assert bench.with_stops(scene) is scene  # no tight stops for a level without the double layer
    tight = dataclasses.replace(scene.numerics, newton_atol=1e-14, newton_stol=1e-12)
    assert "round-off" in tolerance_warning(dataclasses.replace(scene, numerics=tight))
    assert "Debye-layer rows" in tolerance_warning(auto_module._as(base, full))
    import gelfem

    summary = gelfem.run(scene, tmp_path / "o")
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=1, G=1e5)
    print("V/V0", summary["swelling_ratio"], "closed form", Q)
    assert summary["swelling_ratio"] == pytest.approx(Q, rel=4e-13)


def bench_labels():
    return "porous-media (transport stirred)", "chemo-electro-mechanical (solvent darcy)"
