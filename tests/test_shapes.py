"""Gels of any shape (geometry.shape) and the user's own Gmsh geometry (geometry.geo, named
groups in geometry.mesh) against independent references: the closed-form volumes of the
shapes, the shapes' surfaces where the geometry puts them, the statistical swelling written in
closed_forms (not gelfem's theory), the box's own results for a script that rebuilds it, and
the exit 2 of every bad input."""

import math

import numpy as np
import pytest

import closed_forms as ref
from conftest import ROOT, run_cli, scene_toml, summaries_serial_and_two_ranks
from gelfem import scene as scn
from hostile import cli, one_error_line

BOX_GEO = ROOT / "demos" / "box_named.geo"
D = 0.005  # gel diameter / length (m)


def shape_scene(shape, dim, gel, model="electroneutral", **geometry):
    g = {"dim": dim, "shape": shape, "gel": gel, "bath": [0.015] * dim, **geometry}
    return scn.parse({"model": model, "geometry": g, "output": {"xdmf": False, "png": False}})


def gel_volume(smesh) -> float:
    import ufl
    from mpi4py import MPI

    from gelfem import compat
    from gelfem.fem.output.probes import integrate

    dx = ufl.Measure("dx", domain=smesh.mesh, subdomain_data=smesh.cell_tags)
    one = ufl.as_ufl(1.0)
    return integrate(compat.form(one * dx(1, domain=smesh.mesh)), MPI.COMM_WORLD)


def facet_points(smesh, tag) -> np.ndarray:
    """Coordinates of the vertices of the facets tagged ``tag`` (the P1 nodes on them)."""
    from dolfinx import fem

    from gelfem import compat

    m = smesh.mesh
    V = compat.function_space(m, compat.element("Lagrange", compat.cell_name(m), 1))
    dofs = fem.locate_dofs_topological(V, m.topology.dim - 1, smesh.facet_tags.find(tag))
    return V.tabulate_dof_coordinates()[dofs]


# shape, dim, extents, symmetry, the closed-form volume of the meshed part, the surface's
# radius (None: flat), which axes are cut
SHAPES = [
    ("sphere", 2, [D], "quarter", math.pi * D**2 / 4 / 4, D / 2),
    ("cylinder", 2, [D, 2 * D], "half", math.pi * D**2 / 4 / 2, D / 2),
    ("sphere", 3, [D], "eighth", math.pi * D**3 / 6 / 8, D / 2),
    ("cylinder", 3, [D, 0.008], "eighth", math.pi * D**2 / 4 * 0.008 / 8, D / 2),
    ("strip", 2, [0.01, 0.001], "none", 0.01 * 0.001, None),
    ("strip", 3, [0.01, 0.001, 0.004], "quarter", 0.01 * 0.001 * 0.004 / 4, None),
]


@pytest.mark.parametrize("domain", ["gel+bath", "gel"])
@pytest.mark.parametrize("shape,dim,gel,sym,volume,radius", SHAPES)
def test_shape_volumes_groups_and_surfaces(shape, dim, gel, sym, volume, radius, domain):
    """The meshed gel's volume against its closed form (a polygonal surface inscribed in the
    curved one: short by O(h^2 / R^2)), every group non-empty, the gel's surface nodes on the
    sphere / cylinder, the symmetry facets on their planes."""
    from gelfem.fem.mesh import load_mesh

    h0, h1 = 2.5e-4, 1e-3
    s = shape_scene(shape, dim, gel, symmetry=sym, interface_size=h0, bulk_size=h1, growth=1.5)
    sm = load_mesh(s, domain=domain)
    V = gel_volume(sm)
    print(f"{shape} {dim}D {domain}: {sm.cells} cells, 1 - V/V_exact = {1 - V / volume:.3e}")
    if radius is None:
        assert V == pytest.approx(volume, rel=1e-12)
    else:
        # an n-gon inscribed in a circle: short by (2 pi/n)^2/6 = (h/R)^2/6 = 1.7e-3 here;
        # measured 1.6e-3 (disk), 1.3e-3 (cylinder), 4.1e-3 (sphere)
        assert 0 < 1 - V / volume < 0.5 * (h0 / radius) ** 2
    surface = "interface" if domain == "gel+bath" else "surface"
    need = {"gel", surface} | ({"bath", "outer"} if domain == "gel+bath" else set())
    need |= {"symmetry"} if sym != "none" else set()
    for name in need:
        tag = sm.groups[name]
        found = sm.cell_tags.find(tag) if name in ("gel", "bath") else sm.facet_tags.find(tag)
        assert found.size > 0, name
    x = facet_points(sm, sm.groups[surface])
    if shape in ("sphere", "cylinder"):
        r = np.linalg.norm(x[:, : 2 if shape == "cylinder" else dim], axis=1)
        cap = np.zeros(len(r), dtype=bool)  # a cylinder's flat ends
        if dim == 3 and shape == "cylinder":
            cap = np.abs(x[:, 2]) > gel[1] / 2 - 1e-9
        assert np.allclose(r[~cap], D / 2, rtol=1e-9)
    if sym != "none":
        y = facet_points(sm, sm.groups["symmetry"])
        cut = {"half": 1, "quarter": 2, "eighth": 3}[sym]
        assert np.all(np.isclose(y[:, :cut], 0.0, atol=1e-12).any(axis=1))


def test_disk_area_converges_at_rate_two():
    """The disk's area deficit against pi d^2/4 falls as h^2 (a polygon inscribed in the
    circle: 1 - sin(2 pi/n) / (2 pi/n) ~ (2 pi/n)^2 / 6), fitted over three meshes."""
    from gelfem.fem.mesh import load_mesh

    hs, errs = [4e-4, 2e-4, 1e-4], []
    for h in hs:
        s = shape_scene("sphere", 2, [D], symmetry="quarter", interface_size=h, bulk_size=1e-3)
        errs.append(1 - gel_volume(load_mesh(s, domain="gel")) / (math.pi * D**2 / 16))
    rate = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert rate == pytest.approx(2.0, abs=0.15)
    assert errs[-1] == pytest.approx((2 * hs[-1] / D) ** 2 / 6, rel=0.3)  # the n-gon's deficit


def test_distance_grading_follows_the_growth():
    """Cells at the sphere's surface are interface_size, far from it bulk_size, and between
    they grow linearly with the distance d: h0 + (growth - 1) d."""
    from gelfem.fem.mesh import global_h_max, load_mesh

    h0, h1, r = 1e-4, 1e-3, 1.3
    s = shape_scene("sphere", 2, [D], symmetry="quarter", interface_size=h0, bulk_size=h1, growth=r)
    sm = load_mesh(s)
    assert 0.6 * h0 < sm.h_min < 1.05 * h0
    assert global_h_max(sm.mesh) < 1.6 * h1  # a triangle's longest edge, sized by its diameter


# --------------------------------------------------------------------- steady swelling
def porous(shape, dim, gel, sym, bulk):
    g = {"dim": dim, "shape": shape, "gel": gel, "bath": [0.015] * dim, "symmetry": sym, "bulk_size": bulk}
    return scn.parse(
        {
            "model": "porous-media",
            "geometry": g,
            "gel": {"permeability": 1e-12},
            "time": {"scheme": "dG1", "tolerance": 1e-2},
            "output": {"xdmf": False, "png": False},
        }
    )


@pytest.mark.parametrize(
    "shape,dim,gel,sym,bulk",
    [("sphere", 3, [D], "eighth", D / 6), ("cylinder", 2, [D], "quarter", D / 12)],
)
def test_free_sphere_and_disk_swell_to_the_statistical_ratio(shape, dim, gel, sym, bulk):
    """A free sphere (3D) and a free disk (2D plane strain, the cross-section of a long
    cylinder) on the porous-media level, marched to the steady state of the bath change
    2 -> 1 mM: V/V0 is the statistical Q of the Flory-Rehner + Donnan balance written in
    closed_forms (not gelfem's theory), and the centre's Na+ the Donnan value of the diluted
    charge."""
    from mpi4py import MPI

    from gelfem.fem import problem as ce
    from gelfem.fem.blocks.network import gel_forms
    from gelfem.fem.mesh import load_mesh
    from gelfem.fem.output import probes
    from gelfem.fem.stepping.march import march

    s = porous(shape, dim, gel, sym, bulk)
    p = ce.build(s, load_mesh(s))
    ce.donnan_guess(p, s.bath.salt_initial)
    ce.exchange_bath(p, 2.0, 1.0)
    f = gel_forms(p, p.measures().dx)
    for st in march(p, 1e7, 1e-3, 1e6, 1e-2, 400):
        pass
    assert st.t == pytest.approx(1e7)
    Q_ref, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=dim)
    Q = probes.integrate(f["volume"], MPI.COMM_WORLD) / probes.integrate(f["volume0"], MPI.COMM_WORLD)
    print(f"{shape} {dim}D: Q = {Q:.10f}, statistical {Q_ref:.10f}, error {Q / Q_ref - 1:.2e}")
    assert Q_ref > 1.04
    assert Q == pytest.approx(Q_ref, rel=1e-9)  # issue target 1e-4; measured 6.7e-13, 2.4e-13


def test_chemo_electro_mechanical_disk_swells_to_the_statistical_ratio():
    """The free disk (2D quarter, plane strain) in its bath on the chemo-electro-mechanical
    level, at the true Debye length (lambda_D = 9.6 nm in 1 mM: the double layer's share
    lambda_D S/V = 2 lambda_D / R = 7.7e-6), its mesh graded from 1 um at the surface (growth
    2): the bath changed 2 -> 1 mM and marched to the steady state, V/V0 is the statistical Q
    written in closed_forms to 1e-4. The layer is not resolved (h0 ~ 100 lambda_D); what is
    left is the interface cells' share, first order in h0 (equilibrium solves at growth 1.5:
    -5.1e-4, -2.6e-4, -1.3e-4 at h0 = 10, 5, 2.5 um): -6.2e-5 here (dolfinx 0.5.2 and 0.9.0).
    Heavy (tests/heavy.txt)."""
    from mpi4py import MPI

    from gelfem.fem import problem as ce
    from gelfem.fem.blocks.network import gel_forms
    from gelfem.fem.mesh import load_mesh
    from gelfem.fem.output import probes
    from gelfem.fem.stepping.march import march

    geometry = {"dim": 2, "shape": "sphere", "gel": [D], "bath": [0.015] * 2, "symmetry": "quarter"}
    geometry.update(interface_size=1e-6, growth=2.0, bulk_size=2.5e-4)
    s = scn.parse(
        {
            "model": "chemo-electro-mechanical",
            "geometry": geometry,
            "time": {"scheme": "dG1"},
            "output": {"xdmf": False, "png": False},
        }
    )
    p = ce.build(s, load_mesh(s))
    ce.donnan_guess(p, 2.0)
    ce.exchange_bath(p, 2.0, 1.0)
    f = gel_forms(p, p.measures().dx)
    for st in march(p, 2e4, 1e-2, 1e4, 1e-2, 400):  # the bath's slowest mode: ~250 s
        pass
    assert st.t == pytest.approx(2e4)
    Q_ref, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=2)
    Q = probes.integrate(f["volume"], MPI.COMM_WORLD) / probes.integrate(f["volume0"], MPI.COMM_WORLD)
    share = 2 * ref.debye_length(1.0) / (D / 2)
    print(f"disk, chemo-electro-mechanical: Q = {Q:.10f}, statistical {Q_ref:.10f}, {Q / Q_ref - 1:.2e}")
    assert share < 1e-5 and Q_ref > 1.07
    assert Q == pytest.approx(Q_ref, rel=1e-4)  # the 1e-4; measured -6.2e-5


# --------------------------------------------------------------------- the user's geometry
BOX = {"dim": 2, "symmetry": "quarter", "interface_size": 5e-4, "bulk_size": 5e-4}
RESULTS = ("gel_center", "gel_mean", "donnan_potential", "interface_potential", "species_totals_change")


def short_run(geometry, transport):
    from gelfem import api

    s = scn.parse(
        {
            "model": "electroneutral",
            "bath": {"transport": transport},
            "geometry": geometry,
            "time": {"end": 20.0},
            "output": {"xdmf": False, "png": False},
        }
    )
    return api.run(s)


def flat(v):
    if isinstance(v, dict):
        return [x for k in sorted(v) for x in flat(v[k])]
    return list(v) if isinstance(v, list) else [v]


def msh_of_script(path, out):
    """The script meshed by Gmsh alone (named groups, Gmsh's own tag numbers)."""
    from gelfem.geometry.build import gmsh_session

    with gmsh_session() as gmsh:
        gmsh.open(str(path))
        tags = {gmsh.model.getPhysicalName(d, t): t for d, t in gmsh.model.getPhysicalGroups()}
        gmsh.model.mesh.generate(2)
        gmsh.write(str(out))
        gmsh.model.remove()
    return tags


@pytest.mark.parametrize("transport", ["diffusion", "stirred"])
def test_named_box_script_and_its_mesh_give_the_box_results(transport, tmp_path):
    """demos/box_named.geo rebuilds the box of BOX with named groups: the electroneutral run
    (the bath on the mesh, or stirred on the gel alone: the script's gel part) gives the
    box's summary values to 1e-10; so does the script's mesh written by Gmsh alone, whose
    named groups have Gmsh's own tags (not gelfem's numbers)."""
    tags = msh_of_script(BOX_GEO, tmp_path / "named.msh")
    assert tags["interface"] != 11 and tags["gel"] == 1  # Gmsh numbered them in order
    box = short_run(BOX, transport)
    for own in ({"geo": str(BOX_GEO)}, {"mesh": str(tmp_path / "named.msh")}):
        got = short_run({**BOX, **own}, transport)
        assert got["mesh"]["cells"] == box["mesh"]["cells"]
        for key in RESULTS:
            a, b = np.array(flat(got[key]), float), np.array(flat(box[key]), float)
            assert np.allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max()), key


DISK_GEO = """// a quarter disk of radius r in a square bath of half side b, an electrode on the far side
SetFactory("OpenCASCADE");
r = 2.5e-3; b = 7.5e-3;
Rectangle(1) = {0, 0, 0, b, b};
Disk(2) = {0, 0, 0, r, r};
Rectangle(4) = {0, 0, 0, b, b};
BooleanIntersection(3) = { Surface{2}; Delete; }{ Surface{4}; Delete; };
BooleanFragments{ Surface{1}; Delete; }{ Surface{3}; Delete; }
Physical Surface("gel") = {SURFACE_GEL};
Physical Surface("bath") = {SURFACE_BATH};
Physical Curve("interface") = {CURVE_ARC};
Physical Curve("outer") = {CURVE_OUTER};
Physical Curve("electrode") = {CURVE_ELECTRODE};
Physical Curve("symmetry") = {CURVE_SYMMETRY};
"""


def disk_script(path, own_field: bool):
    """The quarter disk as a user's OCC script, its curves found by Gmsh first (their tags
    depend on the fragments), with or without its own background field."""
    from gelfem.geometry.build import gmsh_session

    head = DISK_GEO.split("Physical")[0]
    (path / "probe.geo").write_text(head)
    with gmsh_session() as gmsh:
        gmsh.open(str(path / "probe.geo"))
        kinds = {"arc": [], "outer": [], "electrode": [], "symmetry": [], "gel": [], "bath": []}
        for _, c in gmsh.model.getEntities(2):
            small = gmsh.model.occ.getMass(2, c) < 1e-5
            kinds["gel" if small else "bath"].append(c)
        for _, c in gmsh.model.getEntities(1):
            x = gmsh.model.occ.getCenterOfMass(1, c)
            lo = gmsh.model.getBoundingBox(1, c)
            flat_x, flat_y = abs(lo[3] - lo[0]) < 1e-6, abs(lo[4] - lo[1]) < 1e-6  # (OCC pads)
            if min(abs(x[0]), abs(x[1])) < 1e-9:
                kinds["symmetry"].append(c)
            elif not (flat_x or flat_y):
                kinds["arc"].append(c)
            else:
                kinds["electrode" if flat_x else "outer"].append(c)  # x = b / y = b
        gmsh.clear()
    text = DISK_GEO
    for k, v in kinds.items():
        text = text.replace(f"_{k.upper()}}}", "_" + ", ".join(map(str, v)) + "}")
    text = text.replace("{CURVE_", "{").replace("{SURFACE_", "{")
    if own_field:
        text += "Field[1] = MathEval;\nField[1].F = \"2e-4\";\nBackground Field = 1;\n"
        text += "Mesh.MeshSizeExtendFromBoundary = 0;\nMesh.MeshSizeFromPoints = 0;\n"
    f = path / ("own.geo" if own_field else "disk.geo")
    f.write_text(text)
    return f


@pytest.mark.parametrize("own_field", [False, True])
def test_users_disk_script_keeps_further_groups_and_its_own_field(own_field, tmp_path):
    """A user's OCC script of the quarter disk with a further group (electrode): the named
    groups take gelfem's tags, the electrode is kept (tag >= 101, on x = b), the disk's
    area is pi r^2/4 to O(h^2); gelfem's grading (interface_size at the arc, bulk_size far)
    unless the script sets its own background field (a uniform 2e-4 m)."""
    from gelfem.fem.mesh import global_h_max, load_mesh

    f = disk_script(tmp_path, own_field)
    geo = {"dim": 2, "geo": str(f), "interface_size": 1e-4, "bulk_size": 1e-3, "growth": 1.3}
    s = scn.parse({"model": "electroneutral", "bath": {"transport": "diffusion"}, "geometry": geo})
    sm = load_mesh(s)
    assert sm.named["electrode"] >= 101 and sm.named["interface"] == 11 and sm.named["gel"] == 1
    x = facet_points(sm, sm.named["electrode"])
    assert x.shape[0] > 2 and np.allclose(x[:, 0], 7.5e-3)
    r = np.linalg.norm(facet_points(sm, sm.groups["interface"])[:, :2], axis=1)
    assert np.allclose(r, 2.5e-3, rtol=1e-9)
    h = 1e-4 if not own_field else 2e-4
    assert 0 < 1 - gel_volume(sm) / (math.pi * 2.5e-3**2 / 4) < 2 * (h / 2.5e-3) ** 2
    h_max = global_h_max(sm.mesh)
    assert (h_max < 1.6 * 2e-4) if own_field else (h_max > 5e-4)


@pytest.mark.mpi
def test_disk_in_its_bath_serial_equals_two_ranks(tmp_path):
    """The electroneutral disk with its bath on the mesh (the gel's nodes found from its
    cells, with ghosts): one rank and two give the same summary."""
    d = {
        "model": "electroneutral",
        "geometry": {"dim": 2, "shape": "sphere", "gel": [D], "interface_size": 2.5e-4, "bulk_size": 1e-3},
        "bath": {"transport": "diffusion"},
        "time": {"end": 20.0},
        "output": {"xdmf": False, "png": False},
    }
    a, b = summaries_serial_and_two_ranks(tmp_path, d, "disk")
    assert a["mesh"]["cells"] == b["mesh"]["cells"] and a["steps"] == b["steps"]
    for key in RESULTS:
        assert np.allclose(flat(a[key]), flat(b[key]), rtol=1e-8, atol=1e-12), key
    assert a["gel_center"]["Na"] > a["gel_center"]["Cl"] + 1.9  # the gel's charge: Na - Cl = 2 mM


def test_check_reports_cells_per_debye_length_on_the_curved_surface(tmp_path):
    """`gelfem check` of a disk in its bath: the first cell on the curved surface against the
    Debye length of the gel in the initial bath (closed_forms: the Donnan state's ionic
    strength, the permittivity scaled by 1e6)."""
    h0, k = 2.4e-6, 1e6
    d = {
        "model": "chemo-electric",
        "geometry": {"dim": 2, "shape": "sphere", "gel": [D], "interface_size": h0, "bulk_size": 5e-4},
        "physics": {"permittivity_scaling": k},
    }
    f = tmp_path / "disk.toml"
    f.write_text(scene_toml(d))
    p = run_cli(["check", f])
    assert p.returncode == 0, p.stderr
    st = ref.donnan_1to1(2.0, 2.0)
    debye = ref.debye_length((st["c_plus"] + st["c_minus"]) / 2, eps_r=80.0 * k)
    line = next(ln for ln in p.stdout.splitlines() if "cells per Debye length" in ln)
    assert "(curved)" in line
    assert float(line.split("m: ")[1].split()[0]) == pytest.approx(debye / h0, rel=1e-3)


# --------------------------------------------------------------------- bad input: exit 2
def bad_scene(tmp_path, geometry, mechanics=None, model="electroneutral"):
    d = {"model": model, "geometry": {"dim": 2, **geometry}}
    if mechanics:
        d["mechanics"] = mechanics
    f = tmp_path / "bad.toml"
    f.write_text(scene_toml(d))
    return f


BAD = [
    ({"shape": "torus"}, None, "geometry.shape", "box, sphere, cylinder, strip"),
    ({"shape": "sphere", "gel": [D, D]}, None, "geometry.gel", "needs 1 numbers ([diameter])"),
    ({"shape": "strip", "gel": [D]}, None, "geometry.gel", "[length, thickness]"),
    ({"shape": "sphere", "dim": 1, "gel": [D], "bath": [0.015]}, None, "geometry.shape", "dim = 2 or 3"),
    ({"shape": "sphere", "gel": [0.02]}, None, "geometry.gel", "smaller than the bath"),
    ({"shape": "sphere", "gel": [D], "cells": "hex"}, None, "geometry.cells", "allowed: simplex, quad"),
    ({"geo": "box.msh"}, None, "geometry.geo", "a Gmsh .geo script"),
    ({"geo": "x.geo", "shape": "sphere", "gel": [D]}, None, "geometry.geo", "drop geometry.shape"),
    ({"shape": "strip", "gel": [0.01, 0.001]}, {"boundary": "clamped-end"}, "mechanics.boundary", "none"),
]


@pytest.mark.parametrize("geometry,mechanics,key,allowed", BAD)
def test_bad_shape_input_exits_2_naming_the_key(geometry, mechanics, key, allowed, tmp_path):
    model = "chemo-electro-mechanical" if mechanics else "electroneutral"
    rc, _, err = cli("check", bad_scene(tmp_path, geometry, mechanics, model))
    line = one_error_line(err)
    assert rc == 2 and key in line and allowed in line, line


SCRIPTS = {
    "missing": (
        BOX_GEO.read_text().replace('Physical Curve("outer")', "// "),
        "no physical group named outer",
    ),
    "rejected": ("Point(1) = {0, 0, 0;\n", "Gmsh rejects"),
    "clash": (
        BOX_GEO.read_text() + "Physical Curve(11) = {5};\n",
        "would both be group 11",
    ),
    "dimension": (
        BOX_GEO.read_text() + "Extrude {0, 0, 1e-3} { Surface{1}; }\nPhysical Volume(\"x\") = {1};\n",
        "3D geometry",
    ),
}


@pytest.mark.parametrize("case", sorted(SCRIPTS))
def test_bad_script_exits_2_naming_geometry_geo(case, tmp_path):
    text, says = SCRIPTS[case]
    (tmp_path / "user.geo").write_text(text)
    rc, _, err = cli("check", bad_scene(tmp_path, {"geo": "user.geo"}))
    line = one_error_line(err)
    assert rc == 2 and "geometry.geo" in line and says in line, line


# --------------------------------------------------------------------- a strip held at one end
def test_strip_clamped_at_one_end_expands_freely_far_from_it():
    """A 10 x 1 mm strip (2D plane strain, whole: no symmetry) in its bath, glued at x = -L/2
    (mechanics.boundary = "clamped-end"), expanded by a prescribed pressure (ions decoupled):
    the glued end does not move, and ten thicknesses away from it (Saint-Venant)
    the strip has the free homogeneous stretch lambda of the hand-written stress balance:
    its free end is (lambda - 1) t thicker and not bent."""

    from gelfem.fem import problem as ce
    from gelfem.fem.mesh import load_mesh
    from gelfem.fem.solvers.build import equilibrium_solver

    L, t, p_e = 0.01, 0.001, 3000.0
    s = scn.parse(
        {
            "model": "chemo-electro-mechanical",
            "geometry": {
                "dim": 2,
                "shape": "strip",
                "gel": [L, t],
                "symmetry": "none",
                "interface_size": 1.25e-4,
                "bulk_size": 1e-3,
                "growth": 1.5,
            },
            "mechanics": {"boundary": "clamped-end", "couple_ions": False, "eigen_pressure": p_e},
            "output": {"xdmf": False, "png": False},
        }
    )
    lam, l0 = ref.eigen_stretch_plane_strain(p_e)
    p = ce.build(s, load_mesh(s))
    ce.set_bath(p, 2.0)
    ce.donnan_guess(p, 2.0, lam)
    sol = equilibrium_solver(p)
    res = sol.solve()
    sol.destroy()
    assert res.converged, res
    x = p.one.coordinates("d")[:, :2]
    d = p.one.values(p.w1, "d") * p.data.length

    def at(px, py):
        k = np.flatnonzero(np.hypot(x[:, 0] - px, x[:, 1] - py) < 1e-9)
        assert k.size == 1, (px, py)
        return d[k[0]]

    assert np.abs(at(-L / 2, t / 2)).max() == 0.0 and np.abs(at(-L / 2, -t / 2)).max() == 0.0
    top, bottom = at(L / 2, t / 2), at(L / 2, -t / 2)
    print(
        f"lambda - 1 = {lam - 1:.4e}; free end thickening / (lambda - 1) t - 1 = "
        f"{(top[1] - bottom[1]) / ((lam - 1) * t) - 1:.2e}"
    )
    assert lam > 1.01
    assert top[1] - bottom[1] == pytest.approx((lam - 1) * t, rel=1e-4)  # measured 5.8e-6
    assert top[0] == pytest.approx(bottom[0], rel=1e-3)  # not bent
    assert top[0] > 0.9 * (lam - 1) * L  # the rest of the strip expands, less near the clamp


# --------------------------------------------------------------------- the curved Debye layer
def cylindrical_pb(R_over_debye: float, c_s: float, c_A: float) -> float:
    """The interface potential y(R) = F psi(R) / RT of a charged disk (fixed charge c_A,
    valence -1) of radius R in a 1:1 bath c_s: the cylindrical Poisson-Boltzmann equation in
    units of the bath's Debye length, y'' + y'/x = sinh y + (c_A / 2 c_s) [x < R], y' = 0
    deep in the gel, y = 0 far in the bath, y and y' continuous at x = R: two regions mapped
    onto s in [0, 1] (gel x = R - W (1 - s), bath x = R + W s), solved by solve_bvp."""
    from scipy.integrate import solve_bvp

    W = 15.0  # Debye lengths either side of the surface (the disk is flat deeper in)
    yD = -math.asinh(c_A / (2 * c_s))
    R = R_over_debye

    def rhs(s, u):
        y1, p1, y2, p2 = u
        x1, x2 = R - W * (1 - s), R + W * s  # gel: x1 from R - W to R; bath: R to R + W
        return np.vstack(
            [
                W * p1,
                W * (np.sinh(y1) + c_A / (2 * c_s) - p1 / x1),
                W * p2,
                W * (np.sinh(y2) - p2 / x2),
            ]
        )

    def bc(a, b):
        return np.array([a[1], b[0] - a[2], b[1] - a[3], b[2]])

    s = np.linspace(0, 1, 401)
    guess = np.vstack([yD + 0 * s, 0 * s, yD * np.exp(-W * s) / 2, 0 * s])
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=200000)
    assert sol.success, sol.message
    return float(sol.sol(1.0)[0])


def test_curved_debye_layer_is_the_cylindrical_poisson_boltzmann_solution():
    """The chemo-electric disk (quarter, 2D) in its bath at equilibrium (the Donnan state):
    its Debye length stretched by the permittivity scaling to R / 20, so that the curvature
    moves the interface potential by 2.2 % from the planar value; the potential on the arc
    (its mean over the arc's nodes, and each node) against the cylindrical Poisson-Boltzmann
    solution solved here (scipy solve_bvp), and the centre at Donnan."""
    from gelfem.fem import problem as ce
    from gelfem.fem.mesh import load_mesh
    from gelfem.fem.output.probes import NodeProbe
    from gelfem.fem.solvers.build import equilibrium_solver

    c_s, c_A, R = 1.0, 2.0, D / 2
    debye0 = ref.debye_length(c_s)  # the bath's, at the true permittivity
    debye = R / 20
    k = (debye / debye0) ** 2
    s = scn.parse(
        {
            "model": "chemo-electric",
            "geometry": {
                "dim": 2,
                "shape": "sphere",
                "gel": [D],
                "bath": [0.012, 0.012],
                "symmetry": "quarter",
                "interface_size": debye / 8,
                "bulk_size": 1e-3,
                "growth": 1.1,
            },
            "physics": {"permittivity_scaling": k},
            "gel": {"fixed_charge": c_A},
            "bath": {"salt_initial": c_s, "salt": c_s},
            "output": {"xdmf": False, "png": False},
        }
    )
    p = ce.build(s, load_mesh(s))
    ce.set_bath(p, c_s)
    ce.donnan_guess(p, c_s)
    sol = equilibrium_solver(p)
    res = sol.solve()
    sol.destroy()
    assert res.converged

    def y_at(point):
        pr = NodeProbe(p.W1, point)
        assert pr.distance < 1e-12
        return pr.values(p.w1, p.nf)[p.ns] * p.scales.potential / (ref.R * 293.0 / ref.F)

    x = p.one.coordinates("phi")[:, :2]
    on = np.abs(np.hypot(x[:, 0], x[:, 1]) / R - 1) < 1e-9  # the nodes on the arc
    ys = p.one.values(p.w1, "phi")[on] * p.scales.potential / (ref.R * 293.0 / ref.F)
    y_cyl = cylindrical_pb(R / debye, c_s, c_A)
    yD, y_flat = ref.interface_potential((1, -1), (c_s, c_s), c_A)
    err = ys / y_cyl - 1
    worst = np.abs(err).max()
    print(f"{on.sum()} arc nodes: mean error {ys.mean() / y_cyl - 1:.2e}, each within {worst:.2e}")
    print(f"cylindrical PB {y_cyl:.6f}, planar {y_flat:.6f}")
    assert y_at([0.0, 0.0]) == pytest.approx(yD, rel=1e-6)  # the centre at Donnan
    assert abs(y_cyl / y_flat - 1) > 2e-2  # the curvature matters here (2.2 %)
    assert cylindrical_pb(1e6, c_s, c_A) == pytest.approx(y_flat, rel=2e-6)  # flat: Ohshima (W: 4.5e-7)
    assert on.sum() > 200
    assert ys.mean() == pytest.approx(y_cyl, rel=5e-4)  # measured 8.0e-5
    assert worst < 2e-3  # each node: measured 7.2e-4 (P1 on triangles in the layer)


# --------------------------------------------------------------------- discrete elements
DE_SHAPES = [
    ("sphere", [D], "quarter", 5e-4),  # a quarter disk
    ("strip", [0.006, 0.001], "quarter", 2.5e-4),
]


@pytest.mark.parametrize("shape,gel,sym,bulk", DE_SHAPES)
def test_discrete_elements_on_a_disk_and_a_strip_swell_to_the_statistical_ratio(
    shape, gel, sym, bulk, tmp_path
):
    """The discrete elements on the gel part of a disk and of a strip (2D, quadrilaterals
    recombined by Gmsh from the graded triangles: irregular Hrennikoff cells), the bath
    changed 2 -> 1 mM and marched to the steady state: V/V0 is the statistical Q written in
    closed_forms, the centre's ions the Donnan state of the diluted charge."""
    import meshio

    from gelfem.de.runner import run

    s = scn.parse(
        {
            "model": "discrete-element",
            "geometry": {
                "dim": 2,
                "shape": shape,
                "gel": gel,
                "bath": [0.015] * 2,
                "symmetry": sym,
                "bulk_size": bulk,
                "cells": "quad",
            },
            "time": {"end": 3.0e4},
            "discrete": {"chem_steps": 16},
            "output": {"png": False},
        }
    )
    r = run(s, tmp_path, log=lambda *a: None)
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=2)
    print(
        f"{shape}: {r['mesh']['particles']} particles, Q = {r['swelling_ratio']:.10f}, error "
        f"{r['swelling_ratio'] / Q - 1:.2e}"
    )
    assert Q > 1.07
    assert r["swelling_ratio"] == pytest.approx(Q, rel=3e-7)  # issue target 1e-3; measured 3.0e-8, 1.4e-8
    c_gel, _ = ref.salt_donnan("NaCl", 1.0, 2.0 / Q)
    assert [r["gel_center"]["Na"], r["gel_center"]["Cl"]] == pytest.approx(c_gel, rel=1e-5)
    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "particles.xdmf")) as rd:
        x0, cells = rd.read_points_cells()
        _, pd, _ = rd.read_data(rd.num_steps - 1)
    assert [c.type for c in cells] == ["quad"]
    x = x0[:, :2] + pd["displacement [m]"][:, :2]
    if shape == "sphere":  # the arc's particles on the swollen circle R sqrt(Q)
        arc = np.abs(np.hypot(x0[:, 0], x0[:, 1]) / (D / 2) - 1) < 1e-9
        assert arc.sum() > 5
        assert np.hypot(x[arc, 0], x[arc, 1]) == pytest.approx(D / 2 * math.sqrt(Q), rel=1e-6)
    else:  # the strip's corner at (L/2, t/2) sqrt(Q)
        k = np.argmax(x0[:, 0] + x0[:, 1])
        assert x0[k, :2] == pytest.approx([gel[0] / 2, gel[1] / 2], rel=1e-12)
        assert x[k] == pytest.approx(x0[k, :2] * math.sqrt(Q), rel=1e-6)


# --------------------------------------------------------------------- Tanaka-Fillmore, full series
def test_bead_follows_the_full_tanaka_fillmore_series(tmp_path):
    """demos/bead.toml (a 3D eighth sphere on the porous-media level, tetrahedra of a/4, the
    osmotic pressure stepped by 0.1 %, the ions held): the remaining fraction of its volume
    change within 1 % of the change of Tanaka-Fillmore's full series with the shear modulus
    (closed_forms, M and G of the prestretched gel from closed_forms' energy) over
    t/tau = 0.01 .. 3, tau = a^2 / (pi^2 k M); the end at the stress balance's Q. Heavy
    (tests/heavy.txt); measured 0.0086 (dolfinx 0.5), 0.0080 (0.9)."""
    import csv

    from scipy.optimize import brentq

    from gelfem import api

    s = api.run(ROOT / "demos" / "bead.toml", tmp_path, {"output.xdmf": False, "output.png": False})
    pi0 = ref.donnan_1to1(2.0, 2.0)["pressure"]
    l0 = ref.prestretch(pi0)
    mat = (1.0e4, 0.5, 0.02, 1.8e-5, 293.0, ref.NETWORK_K["neo-hookean"])
    lam = brentq(lambda x: ref.stress(l0 * x, l0**3 * x**3, *mat) - 1.001 * pi0, 0.99, 1.01, xtol=1e-16)
    M, G = ref.moduli(l0)
    a, Dc = D / 2, 1e-14 * M  # the bead's radius; D = k M, its diffusivity
    tau = a**2 / (math.pi**2 * Dc)
    with open(tmp_path / "history.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t [s]"]) for r in rows])
    q = np.array([float(r["swelling_ratio"]) for r in rows])
    remaining = 1 - (q - 1) / (lam**3 - 1)
    window = (t / tau >= 0.01) & (t / tau <= 3)
    err = np.abs(remaining - ref.tanaka_fillmore_remaining(Dc * t / a**2, G / M))[window]
    print(f"bead: {window.sum()} times, largest error {err.max():.4f} of the change")
    assert window.sum() >= 30
    assert s["swelling_ratio"] == pytest.approx(lam**3, rel=1e-7)  # measured 4.5e-9
    assert err.max() < 0.01  # the 1 %
