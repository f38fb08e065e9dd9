"""Gmsh gel-in-bath meshes: physical groups, sizes, and the same mesh through gmshio and meshio."""

import numpy as np
import pytest

from conftest import run_cli, run_mpi
from gelfem import scene as scn
from gelfem.geometry.box import GROUPS, mesh_spec, smallest_debye
from gelfem.geometry.build import read_meshio, write_msh

CASES = [
    ({"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half"}, ("symmetry",)),
    ({"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "none"}, ()),
    ({"dim": 2, "symmetry": "quarter", "growth": 1.3, "bulk_size": 5e-4}, ("symmetry",)),
    ({"dim": 2, "symmetry": "half", "growth": 1.3, "bulk_size": 5e-4, "cells": "simplex"}, ("symmetry",)),
    (
        {
            "dim": 3,
            "bath": [0.015, 0.015, 0.015],
            "gel": [0.005, 0.005, 0.005],
            "symmetry": "eighth",
            "interface_size": 2e-5,
            "growth": 1.5,
            "bulk_size": 1e-3,
        },
        ("symmetry",),
    ),
]


def _scene(geo):
    return scn.parse({"model": "chemo-electric", "geometry": geo})


@pytest.mark.parametrize("geo,extra", CASES)
def test_groups_sizes_and_readers_agree(geo, extra, tmp_path):
    from mpi4py import MPI
    from gelfem.fem.mesh import load_mesh

    s = _scene(geo)
    f = tmp_path / "m.msh"
    rep = write_msh(s, f)
    want = geo.get("interface_size", smallest_debye(s) / 4)
    assert rep.h_min == pytest.approx(want, rel=0.10)
    pts, cells, groups, facets = read_meshio(f)
    sm = load_mesh(s.with_(geometry={"mesh": str(f)}), MPI.COMM_WORLD)
    assert sm.cells == len(cells) == rep.cells
    assert sm.h_min == pytest.approx(rep.h_min, rel=1e-6)
    assert set(facets) == {"interface", "outer", *extra}
    assert groups["gel"].sum() > 0 and groups["bath"].sum() > 0
    assert groups["gel"].sum() + groups["bath"].sum() == len(cells)
    g = np.array(s.geometry.gel) / 2
    b = np.array(s.geometry.bath) / 2
    # every gel cell lies inside the gel box, every bath cell outside it
    centres = pts[cells].mean(axis=1)
    inside = np.all(np.abs(centres) < g, axis=1)
    assert np.array_equal(inside, groups["gel"])
    # interface facets lie on the gel surface, outer facets on the bath surface
    mid = pts[facets["interface"]].mean(axis=1)
    on = np.isclose(np.abs(mid), g, rtol=0, atol=1e-12 * g.max())
    assert np.all(on.any(axis=1)) and np.all(np.abs(mid) <= g + 1e-12)
    mid = pts[facets["outer"]].mean(axis=1)
    assert np.all(np.isclose(np.abs(mid), b, rtol=0, atol=1e-12 * b.max()).any(axis=1))
    if "symmetry" in facets:
        mid = pts[facets["symmetry"]].mean(axis=1)
        assert np.all(np.isclose(mid, 0.0, atol=1e-12 * b.max()).any(axis=1))
    # dolfinx facet tags carry the same groups
    for name in ("interface", "outer", *extra):
        n = sm.facet_tags.find(GROUPS[name]).size
        assert sm.mesh.comm.allreduce(n) == len(facets[name]) or sm.mesh.comm.size > 1


def test_debye_resolved_quarter_mesh_cli(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('model = "chemo-electric"\n[geometry]\ndim = 2\nsymmetry = "quarter"\n')
    p = run_cli(["mesh", toml, "--out", tmp_path / "q.msh"])
    assert p.returncode == 0, p.stderr
    assert "h_min/Debye = 0.25" in p.stdout and "cells" in p.stdout
    spec = mesh_spec(scn.load(toml))
    assert spec.h_min / spec.debye == pytest.approx(0.25, rel=0.1)


def test_grading_is_geometric_and_capped():
    s = _scene(
        {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "growth": 1.2, "bulk_size": 1e-4}
    )
    spec = mesh_spec(s)
    from gelfem.geometry.box import _sizes

    sizes = np.concatenate([_sizes(seg) for seg in spec.axes[0]])
    assert sizes.max() <= 1e-4 * 1.2 + 1e-12
    ratios = sizes[1:] / sizes[:-1]
    assert np.all((ratios < 1.2 + 1e-9) & (ratios > 1 / 1.2 - 1e-9))
    assert sizes.sum() == pytest.approx(0.0075, rel=1e-12)


@pytest.mark.mpi
def test_mesh_loads_the_same_on_two_ranks(tmp_path):
    script = tmp_path / "m.py"
    script.write_text(
        "from mpi4py import MPI\nfrom gelfem import scene\nfrom gelfem.fem.mesh import load_mesh\n"
        "s = scene.parse({'model': 'chemo-electric', "
        "'geometry': {'dim': 2, 'growth': 1.3, 'bulk_size': 5e-4}})\n"
        "m = load_mesh(s)\n"
        "if MPI.COMM_WORLD.rank == 0: print('CELLS', m.cells, m.h_min)\n"
    )
    out = run_mpi([script]).stdout
    s = _scene({"dim": 2, "growth": 1.3, "bulk_size": 5e-4})
    spec = mesh_spec(s)
    line = [ln for ln in out.splitlines() if ln.startswith("CELLS")][0].split()
    assert int(line[1]) == spec.cells
    assert float(line[2]) == pytest.approx(spec.h_min, rel=1e-2)


@pytest.mark.parametrize("dim, symmetry", [(1, "none"), (2, "quarter"), (2, "none")])
def test_outer_faces_by_axis(dim, symmetry):
    """face_facets("x+") etc.: the outer facets on one face of the bath's box. Their total
    length is the face's side (a point in 1D); a face that is a symmetry plane has none."""
    import dolfinx
    import ufl
    from mpi4py import MPI

    from gelfem import compat
    from gelfem.fem import mesh as fem_mesh
    from gelfem.fem import problem as fem_problem

    bath = 0.015
    sc = scn.parse(
        {
            "model": "electroneutral",
            "geometry": {"dim": dim, "symmetry": symmetry, "bath": [bath] * dim, "gel": [0.005] * dim},
            "bath": {"transport": "diffusion"},
            "time": {"end": 1.0},
        }
    )
    prob = fem_problem.build(sc, fem_mesh.load_mesh(sc, MPI.COMM_WORLD))
    mesh = prob.smesh.mesh
    for face in ("x-", "x+", "y-", "y+")[: 2 * dim]:
        facets = prob.face_facets(face)
        tags = dolfinx.mesh.meshtags(mesh, dim - 1, np.sort(facets), np.ones(len(facets), dtype=np.int32))
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags)
        size = MPI.COMM_WORLD.allreduce(
            dolfinx.fem.assemble_scalar(compat.form(1.0 * ds(1, domain=mesh) + 0 * ufl.dx(domain=mesh))),
            op=MPI.SUM,
        )
        on_symmetry = symmetry == "quarter" and face.endswith("-")
        side = bath / 2 if symmetry == "quarter" else bath  # the mesh is in metres
        expected = 0.0 if on_symmetry else side ** (dim - 1)
        assert size == pytest.approx(expected, rel=1e-12, abs=1e-12), face
