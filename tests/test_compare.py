"""`gelfem compare`: every level on one geometry. Values against references written here: the
Donnan state of a 1:1 salt (closed form), the dilution c_A = c_A0 / Q, the deformed gel's
length, FE against DE profiles, serial against `mpirun -n 2`."""

from __future__ import annotations

import csv
import json
import math
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import ROOT, run_cli, run_mpi, run_pvpython

DEMOS = ROOT / "demos"
GEL_HALF = 0.0025  # m, the paper's 5 mm gel
C_A0, SALT0, SALT = 2.0, 2.0, 1.0  # mM


def donnan_1to1(c_fixed: float, salt: float) -> tuple[float, float]:
    """(c+, c-) in a gel with bound anions c_fixed against a 1:1 bath of salt: c+ c- = salt^2,
    c+ = c- + c_fixed."""
    c_minus = (math.sqrt(c_fixed**2 + 4 * salt**2) - c_fixed) / 2
    return c_minus + c_fixed, c_minus


def swelling_ratio_by_hand(dim: int, G=1.0e4, chi=0.5, phi_p=0.02, v1=1.8e-5, T=293.0) -> float:
    """V/V0 of a free gel (``dim`` free directions, plane strain / uniaxial otherwise) after the
    bath change, from the stress balance written out here: Flory-Rehner network + Flory-Huggins
    mixing from the stress-free prepared state, Cauchy stress in a free direction of principal
    stretch L (J the volume ratio to the prepared state)
        sigma = G (L^2 - 1)/J + RT/v1 (ln(1 - phi_p/J) + phi_p/J + chi phi_p^2/J^2),
    equal to the Donnan osmotic pressure RT (sqrt(c_A^2 + 4 c_s^2) - 2 c_s); the reference is
    the gel equilibrated in the 2 mM bath (isotropic prestretch l0), c_A = c_A0 / Q."""
    from scipy.optimize import brentq

    RT = 8.314462618 * T

    def sigma(L, J):
        return G * (L**2 - 1) / J + RT / v1 * (math.log(1 - phi_p / J) + phi_p / J + chi * phi_p**2 / J**2)

    def dpi(c_fixed, salt):
        return RT * (math.sqrt(c_fixed**2 + 4 * salt**2) - 2 * salt)

    # the stable branch: below the network's largest restoring stress (L = sqrt(3) for chi -> 0)
    l0 = brentq(lambda l: sigma(l, l**3) - dpi(C_A0, SALT0), 1.0, math.sqrt(3), xtol=1e-15)
    lam = brentq(lambda x: sigma(l0 * x, l0**3 * x**dim) - dpi(C_A0 / x**dim, SALT), 1.0, 1.5, xtol=1e-15)
    return lam**dim


def _rows(path) -> dict:
    with open(path, newline="") as fh:
        return {r["level"]: r for r in csv.DictReader(fh)}


def _profiles(path) -> dict:
    """{(level, state): {column: array}} from figure7.csv."""
    out: dict = {}
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            d = out.setdefault((r["level"], r["state"]), {})
            for k, v in r.items():
                if k not in ("level", "state"):
                    d.setdefault(k, []).append(float(v))
    return {k: {c: np.array(v) for c, v in d.items()} for k, d in out.items()}


@pytest.fixture(scope="module")
def paper_1d(tmp_path_factory):
    """The paper's scene cut to 1D, every level, --quick (a few seconds per level)."""
    out = tmp_path_factory.mktemp("compare_1d")
    p = run_cli(["compare", DEMOS / "fixed_domain_1d.toml", "--out", out, "--quick"])
    assert p.returncode == 0, p.stderr[-3000:]
    return out


def test_fixed_domain_steady_state_is_donnan(paper_1d):
    """Figure 7, middle: Na 2.4142, Cl 0.4142, c_A 2.0 mM in the gel on a fixed domain; the
    initial state is the Donnan state of the 2 mM bath."""
    na, cl = donnan_1to1(C_A0, SALT)
    assert abs(na - 2.414214) < 1e-6 and abs(cl - 0.414214) < 1e-6
    rows = _rows(paper_1d / "compare.csv")
    prof = _profiles(paper_1d / "figure7.csv")
    for level in ("chemo-electric", "electroneutral"):
        row = rows[level]
        assert row["status"] == "ran"
        assert float(row["gel_center_Na"]) == pytest.approx(na, rel=1e-6)
        assert float(row["gel_center_Cl"]) == pytest.approx(cl, rel=1e-6)
        assert float(row["fixed_charge"]) == pytest.approx(C_A0, rel=1e-12)
        p = prof[(level, "steady")]
        gel = p["X [m]"] < GEL_HALF * 0.95  # clear of the Debye layer
        assert gel.sum() >= 5
        assert np.abs(p["c_Na [mol/m^3]"][gel] - na).max() < 2e-7 * na  # reached: 2.1e-8
        assert np.abs(p["c_Cl [mol/m^3]"][gel] - cl).max() < 2e-7 * na
        assert np.abs(p["c_A [mol/m^3]"][gel] - C_A0).max() < 1e-12
        na0, cl0 = donnan_1to1(C_A0, SALT0)
        p0 = prof[(level, "initial")]
        gel0 = p0["X [m]"] < GEL_HALF * 0.95
        assert np.abs(p0["c_Na [mol/m^3]"][gel0] - na0).max() < 2e-9 * na0  # reached: 1.5e-10
        assert np.abs(p0["c_Cl [mol/m^3]"][gel0] - cl0).max() < 2e-9 * na0
    # the bath far from the gel is the diluted salt
    p = prof[("chemo-electric", "steady")]
    far = p["X [m]"] > 2 * GEL_HALF
    assert np.abs(p["c_Na [mol/m^3]"][far] - SALT).max() < 3e-7  # reached: 3.4e-8


def test_deformed_steady_state_is_diluted_donnan(paper_1d):
    """Figure 7, right: c_A = 2/Q in the swollen gel, the ions the Donnan state of that charge,
    Q the stress balance's (by hand here; the statistical level's too), and the gel (1D)
    longer by the factor Q."""
    rows = _rows(paper_1d / "compare.csv")
    prof = _profiles(paper_1d / "figure7.csv")
    q_stat = float(rows["statistical"]["swelling_ratio"])
    assert q_stat == pytest.approx(swelling_ratio_by_hand(dim=1), rel=2e-9)
    for level in ("chemo-electro-mechanical", "porous-media"):
        row = rows[level]
        q = float(row["swelling_ratio"])
        assert q == pytest.approx(q_stat, rel=2e-6)  # reached: 2.7e-7 (quasi-static level)
        assert row["reference"] == "statistical" and float(row["diff_swelling_ratio"]) < 2e-6
        c_fixed = C_A0 / q
        na, cl = donnan_1to1(c_fixed, SALT)
        assert float(row["fixed_charge"]) == pytest.approx(c_fixed, rel=3e-6)  # reached: 2.8e-7
        assert float(row["gel_center_Na"]) == pytest.approx(na, rel=3e-6)
        assert float(row["gel_center_Cl"]) == pytest.approx(cl, rel=3e-6)  # reached: 4.1e-7
        p = prof[(level, "steady")]
        gel = p["X [m]"] < GEL_HALF * 0.95
        assert np.abs(p["c_A [mol/m^3]"][gel] - c_fixed).max() < 3e-6 * c_fixed
        assert np.abs(p["c_Na [mol/m^3]"][gel] - na).max() < 2e-6 * na  # reached: 1.6e-7
        edge = np.argmin(np.abs(p["X [m]"] - GEL_HALF))
        assert p["x [m]"][edge] == pytest.approx(q * GEL_HALF, rel=2e-9)  # reached: 1.9e-10


def test_not_applicable_level_is_a_row_with_reason(paper_1d):
    rows = _rows(paper_1d / "compare.csv")
    de = rows["discrete-element"]
    assert de["status"] == "skipped" and "geometry.dim" in de["reason"] and "\n" not in de["reason"]
    assert {
        "statistical",
        "electroneutral",
        "porous-media",
        "chemo-electric",
        "chemo-electro-mechanical",
    } <= {k for k, r in rows.items() if r["status"] == "ran"}
    for png in ("figure7.png", "swelling.png"):
        assert (paper_1d / png).stat().st_size > 10_000


def test_pvd_holds_every_level_side_by_side(paper_1d):
    import meshio

    root = ET.parse(paper_1d / "compare.pvd").getroot()
    sets = root.findall("./Collection/DataSet")
    names = [d.get("name") for d in sets]
    assert names == ["electroneutral", "porous-media", "chemo-electric", "chemo-electro-mechanical"]
    spans = []
    for d in sets:
        m = meshio.read(paper_1d / d.get("file"))
        spans.append((m.points[:, 0].min(), m.points[:, 0].max()))
        if d.get("name") == "chemo-electric":
            na, _ = donnan_1to1(C_A0, SALT)
            x0 = m.points[:, 0] - m.points[:, 0].min()
            gel = x0 < GEL_HALF * 0.95
            assert np.abs(m.point_data["c_Na [mol/m^3]"][gel] - na).max() < 1e-5
    for (a0, a1), (b0, b1) in zip(spans, spans[1:]):
        assert a1 < b0  # blocks do not overlap


PVD_BLOCKS = """
import json, sys
from paraview.simple import PVDReader, UpdatePipeline, servermanager
reader = PVDReader(FileName=sys.argv[1])
UpdatePipeline()
it = servermanager.Fetch(reader).NewIterator()
it.InitTraversal()
blocks = []
while not it.IsDoneWithTraversal():
    d = it.GetCurrentDataObject()
    b = d.GetBounds()
    na = d.GetPointData().GetArray("c_Na [mol/m^3]")
    blocks.append({"points": d.GetNumberOfPoints(), "x": [b[0], b[1]], "c_Na": list(na.GetRange())})
    it.GoToNextItem()
print(json.dumps(blocks))
"""


@pytest.mark.skipif(
    not (shutil.which("pvpython") and shutil.which("xvfb-run")), reason="ParaView (pvpython) not installed"
)
def test_paraview_opens_every_level_of_the_pvd(paper_1d, tmp_path):
    import meshio

    script = tmp_path / "blocks.py"
    script.write_text(PVD_BLOCKS)
    pvd = (paper_1d / "compare.pvd").resolve()
    p = run_pvpython([script, pvd])
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("[")]
    assert p.returncode == 0 and lines, p.stdout[-2000:] + p.stderr[-2000:]
    blocks = json.loads(lines[-1])
    sets = ET.parse(pvd).getroot().findall("./Collection/DataSet")
    assert len(blocks) == len(sets) == 4
    rows = _rows(paper_1d / "compare.csv")
    for b, d in zip(blocks, sets):
        assert b["points"] == len(meshio.read(paper_1d / d.get("file")).points)
        q = float(rows[d.get("name")]["swelling_ratio"] or 1.0)
        na, _ = donnan_1to1(C_A0 / q, SALT)  # the gel's plateau: the largest Na
        assert b["c_Na"][1] == pytest.approx(na, rel=1e-5)  # reached: 4.3e-6 (swollen, 1D)
    assert [b["x"][0] < b["x"][1] < c["x"][0] for b, c in zip(blocks, blocks[1:])] == [True] * 3


def test_unknown_level_exits_2(tmp_path):
    p = run_cli(
        ["compare", DEMOS / "fixed_domain_1d.toml", "--out", tmp_path, "--levels", "statistical,fem9"]
    )
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "--levels" in lines[0] and "fem9" in lines[0] and "porous-media" in lines[0]


def test_fe_and_de_steady_profiles_agree(tmp_path):
    """The paper's 2D scene: the porous-media (FE) and discrete-element steady profiles along
    the gel's axis (deformed x, c_A, Na, Cl) agree within 1e-6 (the issue asks 1e-3), both at
    the statistical Q."""
    p = run_cli(
        [
            "compare",
            DEMOS / "swelling.toml",
            "--out",
            tmp_path,
            "--quick",
            "--levels",
            "statistical,porous-media,discrete-element",
        ]
    )
    assert p.returncode == 0, p.stderr[-3000:]
    rows = _rows(tmp_path / "compare.csv")
    prof = _profiles(tmp_path / "figure7.csv")
    fe, de = prof[("porous-media", "steady")], prof[("discrete-element", "steady")]
    assert len(fe["X [m]"]) == len(de["X [m]"]) >= 6
    np.testing.assert_allclose(fe["X [m]"], de["X [m]"], atol=1e-12)
    for col in ("x [m]", "c_A [mol/m^3]", "c_Na [mol/m^3]", "c_Cl [mol/m^3]"):
        scale = np.abs(fe[col]).max()
        assert np.abs(fe[col] - de[col]).max() < 1e-6 * scale, col  # reached: 1.5e-7 (c_A)
    q_stat = float(rows["statistical"]["swelling_ratio"])
    assert q_stat == pytest.approx(swelling_ratio_by_hand(dim=2), rel=2e-9)
    for level in ("porous-media", "discrete-element"):
        q = float(rows[level]["swelling_ratio"])
        assert q == pytest.approx(q_stat, rel=1e-6)  # reached: 1.5e-7 (DE)
        na, _ = donnan_1to1(C_A0 / q, SALT)
        assert float(rows[level]["gel_center_Na"]) == pytest.approx(na, rel=1e-7)  # 2.9e-9
    assert int(rows["discrete-element"]["particles"]) == len(de["X [m]"]) ** 2


@pytest.mark.mpi
def test_compare_under_mpirun_gives_the_serial_csv(paper_1d, tmp_path):
    run_mpi(["-m", "gelfem.cli", "compare", DEMOS / "fixed_domain_1d.toml", "--out", tmp_path, "--quick"])
    ser, par = _rows(paper_1d / "compare.csv"), _rows(tmp_path / "compare.csv")
    assert list(ser) == list(par)
    timed = {"wall_time", "solve_time"}
    for level, a in ser.items():
        b = par[level]
        for col, va in a.items():
            if col in timed:
                continue
            try:
                x, y = float(va), float(b[col])
            except ValueError:
                assert va == b[col], (level, col)
                continue
            assert abs(x - y) <= 1e-7 * max(abs(x), 1e-3), (level, col, x, y)


def test_pressure_stabilisation_is_the_porous_media_row_only():
    from gelfem import scene as scn
    from gelfem.compare import level_overrides

    s = scn.parse(
        {"model": "porous-media", "geometry": {"dim": 1}, "numerics": {"pressure_stabilisation": 0.25}}
    )
    assert "numerics.pressure_stabilisation" not in level_overrides(s, "porous-media")
    for name in ("electroneutral", "chemo-electric", "chemo-electro-mechanical", "discrete-element"):
        assert level_overrides(s, name)["numerics.pressure_stabilisation"] == 0.0


DISK = """model = "electroneutral"
[geometry]
dim = 2
shape = "sphere"
gel = [0.005]
bath = [0.01, 0.01]
symmetry = "quarter"
bulk_size = 5e-4
[physics]
permittivity_scaling = 1.0e8
[gel]
permeability = 1.0e-12
[bath]
salt_initial = 2.0
salt = 1.0
[time]
end = 1.0e4
"""


def test_compare_runs_every_level_on_a_disk(tmp_path):
    """`gelfem compare --quick` on a quarter disk (its Debye length widened to 64 um by the
    permittivity scaling, so that the Debye-resolved levels' mesh stays small): every level
    runs, the discrete elements on the disk's recombined quadrilaterals. The fixed-domain
    levels reach the Donnan state of the diluted bath and the gel-only deforming levels the
    statistical Q of the balance written above (plane strain); the chemo-electro-mechanical
    gel swells less than Q, its wide double layer (2 Debye lengths / R = 5 % of the disk)
    holding less osmotic pressure than the Donnan bulk. Heavy (tests/heavy.txt): 96 s."""
    (tmp_path / "disk.toml").write_text(DISK)
    p = run_cli(["compare", tmp_path / "disk.toml", "--out", tmp_path / "cmp", "--quick"])
    assert p.returncode == 0, p.stderr[-3000:]
    rows = _rows(tmp_path / "cmp" / "compare.csv")
    assert set(rows) == {
        "statistical",
        "electroneutral",
        "porous-media",
        "chemo-electric",
        "chemo-electro-mechanical",
        "discrete-element",
    }
    assert all(r["status"] == "ran" for r in rows.values()), {k: r["reason"] for k, r in rows.items()}
    na, cl = donnan_1to1(C_A0, SALT)
    for level in ("electroneutral", "chemo-electric"):
        assert float(rows[level]["gel_center_Na"]) == pytest.approx(na, rel=1e-6), level
        assert float(rows[level]["gel_center_Cl"]) == pytest.approx(cl, rel=1e-6), level
    Q = swelling_ratio_by_hand(dim=2)
    for level in ("statistical", "porous-media", "discrete-element"):
        assert float(rows[level]["swelling_ratio"]) == pytest.approx(Q, rel=1e-6), level  # 1.6e-10 (CSV)
        na_q, _ = donnan_1to1(C_A0 / Q, SALT)
        assert float(rows[level]["gel_center_Na"]) == pytest.approx(na_q, rel=1e-6), level
    q_cem = float(rows["chemo-electro-mechanical"]["swelling_ratio"])
    assert 1 + 0.8 * (Q - 1) < q_cem < Q  # measured 1.0684: (Q - 1) short by 13 %
    assert int(rows["discrete-element"]["particles"]) > 10


SPHERE = """model = "electroneutral"
[geometry]
dim = 3
shape = "sphere"
gel = [0.005]
bath = [0.01, 0.01, 0.01]
symmetry = "eighth"
bulk_size = 2.5e-3
[gel]
permeability = 1.0e-12
[bath]
salt_initial = 2.0
salt = 1.0
[time]
end = 1.0e4
"""


def test_compare_on_a_sphere_runs_the_gel_levels_and_the_lattice(tmp_path):
    """`gelfem compare --quick` on an eighth of a bead (3D) with the levels that take its gel
    alone: the statistical theory, the electroneutral and porous-media levels on the gel's
    tetrahedra, and the discrete elements on the same gel's hexahedra (Gmsh splits every
    tetrahedron into four). The rigid gel holds the Donnan ions of the diluted bath, every
    deforming level the free swelling Q of the balance written above (3D). (The Debye-resolved
    levels take a sphere too; they are compared on the disk: in 3D their graded bath is large.)
    Heavy (tests/heavy.txt): 34 s (3D forms; the lattice of 51 particles relaxed)."""
    (tmp_path / "sphere.toml").write_text(SPHERE)
    levels = "statistical,electroneutral,porous-media,discrete-element"
    out = tmp_path / "cmp"
    p = run_cli(["compare", tmp_path / "sphere.toml", "--out", out, "--quick", "--levels", levels])
    assert p.returncode == 0, p.stderr[-3000:]
    rows = _rows(out / "compare.csv")
    assert set(rows) == set(levels.split(","))
    assert all(r["status"] == "ran" for r in rows.values()), {k: r["reason"] for k, r in rows.items()}
    na, cl = donnan_1to1(C_A0, SALT)
    assert float(rows["electroneutral"]["gel_center_Na"]) == pytest.approx(na, rel=1e-6)
    assert float(rows["electroneutral"]["gel_center_Cl"]) == pytest.approx(cl, rel=1e-6)
    Q = swelling_ratio_by_hand(dim=3)
    for level in ("statistical", "porous-media", "discrete-element"):
        assert float(rows[level]["swelling_ratio"]) == pytest.approx(Q, rel=1e-6), level  # DE: 3e-10
    assert int(rows["discrete-element"]["particles"]) > 20  # 51 (--quick)


STRIP = """model = "chemo-electro-mechanical"
[geometry]
dim = 2
shape = "strip"
gel = [6.0e-4, 1.0e-4]
bath = [1.0e-3, 3.0e-4]
symmetry = "none"
interface_size = 5.0e-6
bulk_size = 5.0e-5
[gel]
fixed_charge = 0.25
shear_modulus = 1.0e4
chi = 0.5
polymer_fraction = 0.05
[bath]
salt_initial = 1.0
salt = 1.0
[mechanics]
boundary = "clamped-end"
[physics]
permittivity_scaling = 1.1e6
[time]
end = 0.01
dt_initial = 1.0e-3
[[electrodes]]
boundary = "y-"
kind = "reversible"
amplitude = 0.1
[[electrodes]]
boundary = "y+"
kind = "reversible"
amplitude = -0.1
"""


def test_compare_on_the_strip_between_electrodes(tmp_path):
    """`gelfem compare --quick` on the bending strip (demos/bending.toml's scene, a step of
    0.1 A/m^2 for 10 ms): the levels that take electrodes run side by side with their
    electrodes' potentials, currents and charges, the cell voltage and the strip's tip
    deflection; the gel-only levels are rows skipped with the reason. The charge passed is
    the current's integral, i L t (L = 1 mm, the electrode's length in 2D); the two levels'
    cell voltages agree (the strip deforms by nanometres; their difference is of the order of
    the deforming gel's swelling from its reference, V/V0 - 1 = -6e-4)."""
    (tmp_path / "strip.toml").write_text(STRIP)
    p = run_cli(["compare", tmp_path / "strip.toml", "--out", tmp_path / "cmp", "--quick"])
    assert p.returncode == 0, p.stderr[-3000:]
    rows = _rows(tmp_path / "cmp" / "compare.csv")
    assert list(rows) == [
        "statistical",
        "electroneutral",
        "porous-media",
        "chemo-electric",
        "chemo-electro-mechanical",
        "discrete-element",
    ]
    for level in ("statistical", "porous-media", "discrete-element"):
        assert rows[level]["status"] == "skipped" and "cannot take electrodes" in rows[level]["reason"]
    assert rows["electroneutral"]["status"] == "ran" or "electrodes" in rows["electroneutral"]["reason"]
    ce, cem = rows["chemo-electric"], rows["chemo-electro-mechanical"]
    for r in (ce, cem):
        assert r["status"] == "ran", r["reason"]
        assert float(r["electrode0_current"]) == pytest.approx(0.1 * 1e-3, rel=1e-12)
        assert float(r["electrode0_charge"]) == pytest.approx(0.1 * 1e-3 * 0.01, rel=1e-9)
        assert float(r["electrode1_charge"]) == pytest.approx(-0.1 * 1e-3 * 0.01, rel=1e-9)
        assert float(r["voltage"]) > 0  # the current enters at electrode0 (y-)
    assert ce["tip_deflection"] == "" and float(cem["tip_deflection"]) < 0  # towards y-
    assert cem["electrode_reference"] == "chemo-electric"
    assert float(cem["voltage"]) == pytest.approx(
        float(ce["voltage"]), rel=5e-3
    )  # measured 5.3e-4 (7.5e-4 without --quick)
    assert float(cem["diff_voltage"]) < 5e-3
    assert "voltage [V]" in p.stdout and "cannot take electrodes" in p.stdout
