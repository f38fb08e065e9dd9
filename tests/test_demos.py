"""The demos, run as a user would (shortened under CI=true where they are long, through the
Python API's overrides). Every demos/*.toml is run: those without a test of their own by
``test_every_other_demo``."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

import closed_forms as ref
from conftest import ROOT, run_cli, run_mpi

DEMOS = ROOT / "demos"
# CI=true: shorter runs of the long demos (dotted scene keys, as gelfem.run takes them)
SHORT = {
    "fixed_domain.toml": {"time.end": 2.0},
    # the first 50 ms on a coarser bulk mesh (Debye-resolved at the interface as in the file)
    "swelling.toml": {"time.end": 0.05, "geometry.bulk_size": 1e-3, "geometry.growth": 1.6},
    "swelling_darcy.toml": {"time.end": 0.05, "geometry.bulk_size": 1e-3, "geometry.growth": 1.6},
    "bending_darcy.toml": {"time.end": 0.01},
}
RUN = "import json, sys, gelfem; gelfem.run(sys.argv[1], sys.argv[2], json.loads(sys.argv[3]))"


def _run(scene: Path, out: Path, mpi: bool = False, overrides: dict | None = None) -> dict:
    """Without overrides the command line in a fresh process; with them ``gelfem.run`` (in
    this process, or under mpirun -n 2)."""
    if mpi:
        run_mpi(["-c", RUN, scene, out, json.dumps(overrides or {})])
    elif overrides:
        import gelfem

        gelfem.run(scene, out, overrides)
    else:
        p = run_cli(["run", scene, "--out", out])
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


# serial = 2 ranks on the paper's 2D scene: under CI on a coarser bulk mesh (the same
# Debye-resolved interface; ~3x fewer cells)
COARSE_2D = {"geometry.bulk_size": 1e-3, "geometry.growth": 1.6} if os.environ.get("CI") else {}


def _short(name: str) -> dict:
    return SHORT.get(name, {}) if os.environ.get("CI") else {}


FIXED_KEYS = {
    "model",
    "dolfinx_version",
    "wall_time",
    "final_time",
    "gel_center",
    "donnan_potential",
    "interface_potential",
    "swelling_ratio",
    "mesh",
    "steps",
    "newton_iterations",
}
OWN_TESTS = {
    "statistical.toml",
    "fixed_domain_1d.toml",
    "fixed_domain.toml",
    "swelling.toml",
    "swelling_darcy.toml",
    "cube_de.toml",
    "fiber.toml",  # test_de.py::test_fiber_demo_swells_to_statistical_ratio
    "bending.toml",  # test_bending.py (its scene), test_demo_scripts.py::check_bending
    "bead.toml",  # test_demo_scripts.py::check_bead (Tanaka-Fillmore's series)
    "strip.toml",  # test_demo_scripts.py::check_strip (the free strip's stretch)
    "bode.toml",  # test_demo_scripts.py::check_bode (its step response's transform)
}

# the paper's gel (c_A0 = 2 mM, bath 2 -> 1 mM NaCl) by closed_forms, not by gelfem
Q_PLANE = ref.swelling("NaCl", 2.0, 1.0, 2.0, 2)[0]
Q_3D = ref.swelling("NaCl", 2.0, 1.0, 2.0, 3)[0]
INITIAL, FINAL = ref.donnan_1to1(2.0, 2.0), ref.donnan_1to1(1.0, 2.0)


def _ions(s, key="gel_center"):
    return [s[key]["Na"], s[key]["Cl"]]


def _donnan(c_s, c_A):
    d = ref.donnan_1to1(c_s, c_A)
    return [d["c_plus"], d["c_minus"]]


def _swollen(s, Q, tol_q, tol_c):
    """The statistical state: Q, and at the centre the Donnan ions of the diluted c_A0 / Q."""
    assert s["swelling_ratio"] == pytest.approx(Q, rel=tol_q)
    assert _ions(s) == pytest.approx(_donnan(1.0, 2.0 / Q), rel=tol_c)


def _check_auto(s, _out):  # ask equilibrium, plane: the statistical level (reached 2.9e-13, 2e-13)
    assert s["model"] == "statistical"
    _swollen(s, Q_PLANE, 3e-12, 2e-12)


def _check_bench_1d(s, _out):
    """200 s of the paper's 1D case: against the thin-double-layer limit solved in the test
    (closed_forms.gel_bath_1d: finite volumes, scipy BDF; its own mesh error 1e-7), the
    double layer being 1e-6 of the gel (reached 3.7e-5 at the centre, 7.9e-5 for the mean)."""
    x, cl, mean = ref.gel_bath_1d(INITIAL["c_minus"], 1.0, 1.0, 2.0, 1e-7, 0.0025, 0.0075, 200.0, n=50)
    centre = cl[0] - (cl[1] - cl[0]) / 8  # the cell centres' parabola at x = 0
    assert s["gel_center"]["Cl"] == pytest.approx(centre, rel=3e-4)
    assert s["gel_mean"]["Cl"] == pytest.approx(mean, rel=5e-4)
    assert s["gel_center"]["Na"] - s["gel_center"]["Cl"] == pytest.approx(2.0, rel=1e-12)


def _check_electroneutral(s, _out):  # 3000 s = 48 diffusion times: the new Donnan state (2e-12)
    assert _ions(s) == pytest.approx(_donnan(1.0, 2.0), rel=2e-11)
    assert _ions(s, "gel_mean") == pytest.approx(_donnan(1.0, 2.0), rel=2e-11)


def _check_porous_media(s, _out):  # 1e6 s: the plane-strain statistical state (1.4e-12, 1.2e-12)
    _swollen(s, Q_PLANE, 1e-11, 1e-11)
    assert s["swelling_monotone"] is True


def _check_bending_darcy(s, out: Path):
    """The strip with its permeating solvent bends towards y+ (Doi's local equilibrium: the
    face in more salt, y+, swells less than the depleted one; levels.md) from its first slab
    with the current on (CI: to 10 ms): the tip deflection and the curvature grow from their t = 0 values,
    the other way from bending.toml's instant solvent."""
    h = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
    on = (h["t_s"] > 1e-3) & (h["t_s"] <= 0.5)  # the current on (after 0.5 s the strip relaxes)
    assert on.sum() >= 3
    assert np.all(h["tip_deflection_m"][on] > h["tip_deflection_m"][0])
    assert np.all(h["curvature_1m"][on] > h["curvature_1m"][0])
    assert s["strip"]["mean_curvature"] > h["mean_curvature_1m"][0]


CHECKS = {
    "auto.toml": _check_auto,
    "bending_darcy.toml": _check_bending_darcy,
    "bench_1d.toml": _check_bench_1d,
    "electroneutral.toml": _check_electroneutral,
    "porous_media.toml": _check_porous_media,
}


@pytest.mark.parametrize(
    "scene", [p for p in sorted(DEMOS.glob("*.toml")) if p.name not in OWN_TESTS], ids=lambda p: p.name
)
def test_every_other_demo(tmp_path, scene):
    """Each demo ends where theory puts it (CHECKS: a new demo adds its physical check)."""
    assert scene.name in CHECKS, f"add a physical check of demos/{scene.name} to CHECKS"
    s = _run(scene, tmp_path, overrides=_short(scene.name))
    assert FIXED_KEYS <= set(s)
    CHECKS[scene.name](s, tmp_path)  # the summary and the run's directory


def test_statistical_demo(tmp_path):
    s = _run(DEMOS / "statistical.toml", tmp_path)
    assert FIXED_KEYS <= set(s)
    assert s["mesh"] is None and s["steps"] is None
    _swollen(s, Q_3D, 2e-13, 2e-13)  # reached 1.9e-14, 1.3e-14
    assert s["gel_center"]["Na"] == pytest.approx(s["gel_center"]["Cl"] + s["fixed_charge"], rel=1e-12)
    p = run_cli(["curves", DEMOS / "statistical.toml", "--out", tmp_path / "curves"])
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "curves" / "statistical_curves.png").stat().st_size > 20000
    lines = (tmp_path / "curves" / "salt_curve.csv").read_text().splitlines()
    assert len(lines) == 62


def _check_outputs(out: Path, dim: int):
    import xml.etree.ElementTree as ET

    import h5py

    assert (out / "fields.png").stat().st_size > 10000
    assert (out / "history.png").stat().st_size > 10000
    rows = (out / "history.csv").read_text().splitlines()
    assert rows[0].startswith("t [s]") and len(rows) > 3
    # the XDMF that ParaView opens: every attribute's data exists in the HDF5 file
    tree = ET.parse(out / "fields.xdmf")
    attrs = tree.findall(".//Attribute")
    names = {a.get("Name") for a in attrs}
    assert {"c_Na [mol/m^3]", "c_Cl [mol/m^3]", "psi [V]", "charge density [C/m^3]"} <= names
    with h5py.File(out / "fields.h5", "r") as h5:
        for a in attrs:
            path = a.find("DataItem").text.strip().split(":")[1]
            assert path in h5 and h5[path].shape[0] > 0
        geom = tree.find(".//Geometry/DataItem").text.strip().split(":")[1]
        assert h5[geom].shape[1] == dim or dim == 1


def test_fixed_domain_1d_reaches_paper_values(tmp_path):
    s = _run(DEMOS / "fixed_domain_1d.toml", tmp_path)
    assert FIXED_KEYS <= set(s)
    assert s["gel_center"]["Na"] == pytest.approx(2.414214, abs=2e-6)
    assert s["gel_center"]["Cl"] == pytest.approx(0.414214, abs=2e-6)
    assert s["donnan_potential"] == pytest.approx(-0.02225, abs=1e-5)
    assert s["mesh"]["h_min_over_debye"] == pytest.approx(0.25, rel=0.02)
    assert s["min_concentration"] > 0
    _check_outputs(tmp_path, 1)


def _early_fixed_domain_bounds(s, t=2.0, a=0.0025, D=1e-7):
    """The first seconds (CI's short run; its 0.25 mm cells do not resolve sqrt(D t) =
    0.45 mm, so no reference to a few digits): the gel's Cl- is a Dirichlet problem whose
    surface value lies between the Donnan value of the new bath (a stirred bath: the most
    loss) and the planar self-similar value f(c_b) (closed_forms.planar_interface: a bath
    that takes the ions from a plane face; a convex gel's bath dilutes faster), so by the
    comparison principle the gel-mean Cl- lies between g + (c0 - g) S^2, S the slab's
    remaining fraction, for those two values g; and the centre's potential between the
    Donnan potentials of the new bath and of the planar interface's bath c_b."""
    c0, c1 = INITIAL["c_minus"], FINAL["c_minus"]
    g, c_b = ref.planar_interface(c0, 1.0, 2.0)
    S2 = ref.slab_remaining(D, a, t) ** 2
    most, least = c1 + (c0 - c1) * S2, g + (c0 - g) * S2
    print(f"gel-mean Cl- {s['gel_mean']['Cl']:.5g} in ({most:.5g}, {least:.5g})")
    assert most < s["gel_mean"]["Cl"] < least  # measured 1.0587 in (0.9378, 1.0678)
    psi_b = ref.donnan_1to1(c_b, 2.0)["psi"]
    assert FINAL["psi"] < s["donnan_potential"] < psi_b  # measured -16.58 mV in (-22.25, -16.07)


def test_fixed_domain_2d_paper_case(tmp_path):
    """The paper's test case 1 in 2D (quarter, Debye-resolved). Full run unless CI shortens it."""
    scene = DEMOS / "fixed_domain.toml"
    short = bool(_short(scene.name))
    s = _run(scene, tmp_path / "out", overrides=_short(scene.name))
    assert s["mesh"]["h_min_over_debye"] <= 0.26
    assert s["gel_center"]["Na"] - s["gel_center"]["Cl"] == pytest.approx(2.0, rel=1e-12)  # neutral
    if short:
        _early_fixed_domain_bounds(s)
    else:
        assert s["gel_center"]["Na"] == pytest.approx(2.414214, abs=1e-5)
        assert s["gel_center"]["Cl"] == pytest.approx(0.414214, abs=1e-5)
    _check_outputs(tmp_path / "out", 2)


@pytest.mark.mpi
def test_fixed_domain_2d_two_ranks_short(tmp_path):
    # equal slabs: adaptive step decisions are discontinuous in round-off, and a different
    # slab sequence differs by the (small) time-discretisation error, not by round-off
    # (20 slabs of 1 ns: the double layer relaxing after the bath exchange, the stiffest phase)
    over = {
        "time.end": 2.0e-8,
        "time.dt_initial": 1.0e-9,
        "time.adaptive": False,
        # ns slabs need the tight Newton stops (the default residual stop gave -0.0193 V here)
        "numerics.newton_atol": 1e-14,
        "numerics.newton_rtol": 1e-12,
        "numerics.newton_stol": 1e-12,
        "numerics.newton_max_it": 40,
    }
    over.update(COARSE_2D)
    scene = DEMOS / "fixed_domain.toml"
    a = _run(scene, tmp_path / "serial", overrides=over)
    b = _run(scene, tmp_path / "par", mpi=True, overrides=over)
    for k in ("Na", "Cl"):
        assert a["gel_center"][k] == pytest.approx(b["gel_center"][k], rel=1e-8)
    # The potential in this phase is ill-conditioned (electroneutral bulk, ell^2/h^2 ~ 1e-10):
    # serial MUMPS, serial PETSc LU and 2-rank MUMPS agree to ~5e-6, not 1e-8 (measured).
    assert b["interface_potential"] == pytest.approx(a["interface_potential"], rel=2e-5)
    assert b["donnan_potential"] == pytest.approx(a["donnan_potential"], rel=2e-5)
    # and it is near the Newton-converged value, computed here: the same slabs with full
    # Newton (a fresh Jacobian each iteration, quadratic) and stops at 1e-15 / 1e-13 / 1e-13.
    # The modified Newton of the run above stops 5.9e-4 (interface) and 3.0e-4 (Donnan) short
    # of it (measured). The reference itself is good to ~6e-5, the conditioning limit of this
    # phase: full Newton with the run's stops (1e-12) differs from it by 5.8e-5 / 4.0e-5, and
    # stops of 1e-14 are below the round-off floor (Newton cannot reach them in 40 iterations).
    tight = dict(
        over,
        **{
            "numerics.newton_atol": 1e-15,
            "numerics.newton_rtol": 1e-13,
            "numerics.newton_stol": 1e-13,
            "numerics.reuse_factorisation": False,
        },
    )
    c = _run(scene, tmp_path / "tight", overrides=tight)
    for k in ("interface_potential", "donnan_potential"):
        print(
            f"{k}: 2 ranks / serial - 1 = {b[k] / a[k] - 1:.3g}, serial / tight - 1 = {a[k] / c[k] - 1:.3g}"
        )
    assert a["interface_potential"] == pytest.approx(c["interface_potential"], rel=1.5e-3)
    assert a["donnan_potential"] == pytest.approx(c["donnan_potential"], rel=1e-3)
    assert a["steps"] == b["steps"] == 20
    _check_outputs(tmp_path / "par", 2)


@pytest.mark.mpi
def test_fixed_domain_2d_two_ranks_adaptive(tmp_path):
    over = {"time.end": 2.0 if os.environ.get("CI") else 20.0, **COARSE_2D}
    scene = DEMOS / "fixed_domain.toml"
    a = _run(scene, tmp_path / "serial", overrides=over)
    b = _run(scene, tmp_path / "par", mpi=True, overrides=over)
    assert a["steps"] == b["steps"]
    for k in ("Na", "Cl"):
        assert a["gel_center"][k] == pytest.approx(b["gel_center"][k], rel=1e-8)
        assert a["gel_mean"][k] == pytest.approx(b["gel_mean"][k], rel=1e-8)
    assert a["interface_potential"] == pytest.approx(b["interface_potential"], rel=1e-8)


def test_swelling_demo_darcy(tmp_path):
    """demos/swelling_darcy.toml (the paper's scene with permeation): full run to 1e6 s unless
    CI shortens it to the first 50 ms. No jump: the gel swells at the solvent's pace."""
    scene = DEMOS / "swelling_darcy.toml"
    short = bool(_short(scene.name))
    s = _run(scene, tmp_path / "out", overrides=_short(scene.name))
    assert FIXED_KEYS <= set(s) and s["solvent"] == "darcy" and s["permeability"] == 1e-14
    assert s["fixed_charge_change"] < 1e-10
    Q = Q_PLANE  # closed_forms, not the run's "statistical"
    assert s["swelling_monotone"] is True
    if short:  # 50 ms: the consolidation layer only (the instant model is at 1.34 by then)
        # linear theory: Terzaghi's early degree on both drained faces, c_v = k M_eff (the
        # network's M plus the Donnan modulus): 2.9e-3 of the swelling; measured 1.6x that
        # (the Darcy bath condition's artefact, issue 33; 2.9x in 1D at 1 s), bounded at 4x
        l0 = ref.prestretch(INITIAL["pressure"])
        M = ref.constrained_modulus(l0) + ref.donnan_modulus(1.0, 2.0)
        U = 1 - (1 - ref.terzaghi_degree(1e-14 * M * 0.05 / 0.0025**2)) ** 2
        print(f"50 ms: {(s['swelling_ratio_max'] - 1) / (Q - 1):.3g} of the swelling, linear theory {U:.3g}")
        assert 0 < s["swelling_ratio_max"] - 1 < 4 * U * (Q - 1)
        # 2.5 mm from the surface nothing has moved yet (reached 1.5e-8, 4.8e-8)
        assert _ions(s) == pytest.approx([INITIAL["c_plus"], INITIAL["c_minus"]], rel=2e-7)
        assert s["gel_center_fixed_charge"] == pytest.approx(2.0, rel=5e-7)
    else:
        assert s["swelling_ratio"] == pytest.approx(Q, rel=1e-4)
        assert s["swelling_ratio_max"] - Q < 1e-3 * (Q - 1)
        assert s["gel_center_fixed_charge"] == pytest.approx(2.0 / Q_PLANE, rel=1e-4)
    _check_outputs(tmp_path / "out", 2)
    import xml.etree.ElementTree as ET

    names = {a.get("Name") for a in ET.parse(tmp_path / "out" / "fields.xdmf").findall(".//Attribute")}
    assert {"displacement [m]", "solvent potential [Pa]"} <= names


def test_swelling_demo_instant_model(tmp_path):
    """demos/swelling.toml (mechanics.solvent = "instant"): full run (~2 min) unless CI
    shortens it to the first 50 ms. The trapped ions swell the gel at once."""
    scene = DEMOS / "swelling.toml"
    short = bool(_short(scene.name))
    s = _run(scene, tmp_path / "out", overrides=_short(scene.name))
    out = tmp_path / "out"
    assert FIXED_KEYS <= set(s) and s["mesh"]["h_min_over_debye"] <= 0.26
    assert s["fixed_charge_change"] < 1e-10 and s["solvent"] == "instant"
    # the trapped ions at t = 0+: the stress balance with the gel's ions diluted by the
    # swelling and the new bath (closed_forms.trapped_swelling, 1.3392); measured 8.7e-4
    # below it in the short run (the ions start to leave in the first slab)
    jump = ref.trapped_swelling(2.0, 1.0, 2.0, 2)
    print(f"swelling_ratio_max {s['swelling_ratio_max']:.6g}, trapped-ion jump {jump:.6g}")
    assert s["swelling_ratio_max"] == pytest.approx(jump, rel=3e-3)
    if short:
        assert Q_PLANE < s["swelling_ratio"] < s["swelling_ratio_max"]  # settling from the jump
    else:
        assert s["swelling_ratio"] == pytest.approx(Q_PLANE, rel=1e-4)
        assert s["gel_center"]["Na"] < 2.414214  # below the fixed domain (fig. 7)
        assert s["gel_center_fixed_charge"] == pytest.approx(2.0 / Q_PLANE, rel=1e-4)
    _check_outputs(out, 2)
    for png in ("profiles.png", "swelling.png"):
        assert (out / png).stat().st_size > 10000
    import xml.etree.ElementTree as ET

    names = {a.get("Name"): a for a in ET.parse(out / "fields.xdmf").findall(".//Attribute")}
    assert {"displacement [m]", "c_A [mol/m^3]"} <= set(names)
    assert names["displacement [m]"].get("AttributeType") == "Vector"
    # the .pvd for "Warp By Vector": all fields on one grid, each piece listed once
    pvtu = sorted(out.glob("fields0*.pvtu"))[-1].read_text()
    assert pvtu.count("<Piece ") == 1 and 'Name="displacement [m]"' in pvtu
    rows = np.loadtxt(out / "profiles.csv", delimiter=",", skiprows=1)
    first = rows[rows[:, 0] == 0.0]
    # c_A0 before the change, away from the gel-side double layer (there the lower osmotic
    # pressure of the layer lets the network contract by a few per cent over ~10 nm)
    gel = (first[:, 1] < 0.0025 - 1e-6) & (first[:, 3] > 0)
    assert first[gel, 3] == pytest.approx(2.0, rel=1e-5)


CUBE_TOL = 1.8e-5  # measured 1.79e-6 (30 chemical steps)


def test_cube_de_demo(tmp_path):
    """demos/cube_de.toml: the 3D discrete-element gel cube reaches the 3D statistical ratio."""
    import closed_forms as ref

    s = _run(DEMOS / "cube_de.toml", tmp_path)
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=3)  # the hand-written balance
    assert s["swelling_ratio"] == pytest.approx(Q, rel=CUBE_TOL)
    assert s["mesh"]["particles"] == 11**3
    for f in ("particles.xdmf", "particles.png", "outline.png", "swelling.png"):
        assert (tmp_path / f).stat().st_size > 1000


@pytest.mark.mpi
def test_numpy_models_under_mpirun_run_once_and_match_serial(tmp_path):
    """The statistical and DE models are serial: under mpirun -n 2 rank 0 computes and
    writes, and the summary equals the serial one."""
    for demo in ("fiber.toml", "statistical.toml"):
        a = _run(DEMOS / demo, tmp_path / f"ser_{demo}")
        p = run_mpi(["-m", "gelfem.cli", "run", DEMOS / demo, "--out", tmp_path / f"par_{demo}"])
        b = json.loads((tmp_path / f"par_{demo}" / "summary.json").read_text())
        assert b["swelling_ratio"] == pytest.approx(a["swelling_ratio"], rel=1e-12)
        for k in a["gel_center"]:
            assert b["gel_center"][k] == pytest.approx(a["gel_center"][k], rel=1e-12)
        assert p.stdout.count("gel_center") == 1  # one rank prints
