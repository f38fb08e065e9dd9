"""Gels of any shape in their bath (or alone) with Gmsh's OpenCASCADE kernel: sphere (a disk in
2D), cylinder (axis z; its cross-section, a disk, in 2D) and strip (a thin plate: length along
x, thickness along y, width along z), centred in the bath box.

The symmetry planes of ``geometry.symmetry`` (x = 0, then y = 0, then z = 0) cut the gel and the
bath; the cells are simplices (in 2D optionally recombined into quadrilaterals, :func:`recombine`),
graded by a Distance field from the gel's surface (:func:`grade_from`): h0 = ``interface_size``
on it, growing by ``growth`` per cell (a linear size h0 + (growth - 1) d at distance d, Gmsh's
Threshold field) up to ``bulk_size``.

Physical groups as ``scene_spec.MESH_GROUPS`` (gel in bath) or ``GEL_ONLY_GROUPS`` (the gel
alone), each with its tag and name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..scene_spec import GEL_ONLY_GROUPS, MESH_GROUPS

SYMMETRIC_AXES = {"none": 0, "half": 1, "quarter": 2, "eighth": 3}


def extents(shape: str, dim: int, gel: tuple) -> tuple[float, ...]:
    """The side lengths of the box around the gel, one per axis (m)."""
    if shape in ("sphere", "cylinder") and dim >= 2:
        across = (gel[0],) * 2
        return across if dim == 2 else across + ((gel[0],) if shape == "sphere" else (gel[1],))
    return tuple(gel)


def extent_counts(shape: str, dim: int) -> tuple[int, ...]:
    """How many numbers ``geometry.gel`` takes for ``shape`` in ``dim``."""
    return {
        "box": (dim,),
        "sphere": (1,),
        "cylinder": (1, 2) if dim == 2 else (2,),
        "strip": (dim,),
    }[shape]


def volume_and_surface(shape: str, dim: int, gel: tuple) -> tuple[float, float]:
    """The whole gel's volume (area in 2D) and surface (perimeter in 2D), for size estimates."""
    a = extents(shape, dim, gel)
    if shape in ("sphere", "cylinder") and dim == 2:
        return math.pi * a[0] ** 2 / 4, math.pi * a[0]
    if shape == "sphere":
        return math.pi * a[0] ** 3 / 6, math.pi * a[0] ** 2
    if shape == "cylinder":
        return math.pi * a[0] ** 2 / 4 * a[2], math.pi * a[0] * (a[0] / 2 + a[2])
    vol = math.prod(a)
    return vol, sum(2 * vol / s for s in a)


@dataclass(frozen=True)
class ShapeSpec:
    shape: str
    dim: int
    gel: tuple[float, ...]  # the scene's extents of the shape
    bath: tuple[float, ...] | None  # bath sides; None: the gel alone
    symmetric: int  # the first ``symmetric`` axes are cut at 0
    interface_size: float
    bulk_size: float
    growth: float
    debye: float
    quads: bool = False  # the triangles recombined into quads (2D), the tetrahedra split into hexahedra (3D)

    @property
    def groups(self) -> dict:
        return MESH_GROUPS if self.bath is not None else GEL_ONLY_GROUPS

    def estimated_cells(self) -> int:
        """Cells the graded simplex mesh will have, roughly (Gmsh gives ~2.3/h^2 triangles per
        area and ~6/h^3 tetrahedra per volume): the graded layers on the surface's sides plus
        the rest at bulk size."""
        n, h0, h1, r = self.dim, self.interface_size, self.bulk_size, self.growth
        per = 2.3 if n == 2 else 6.0
        vol, area = volume_and_surface(self.shape, n, self.gel)
        total = math.prod(self.bath) if self.bath is not None else vol
        layers = area / ((r - 1) * (n - 1)) * (h0 ** (1 - n) - h1 ** (1 - n)) if h0 < h1 else 0.0
        sides = 2 if self.bath is not None else 1
        share = 0.5**self.symmetric
        return int(per * share * (total / h1**n + sides * layers)) + 1


def build(spec: ShapeSpec, gmsh, name: str = "shape") -> None:
    """Add the shape (in its bath, or alone) to an initialised ``gmsh`` and mesh it."""
    gmsh.model.add(name)
    occ, dim = gmsh.model.occ, spec.dim
    big = 4 * max(spec.bath or extents(spec.shape, dim, spec.gel))
    gel = _clip(occ, _gel_solid(occ, spec), spec, big)
    if spec.bath is None:
        occ.synchronize()
        cells = {"gel": [t for _, t in gel]}
    else:
        bath = _clip(occ, [(dim, _box(occ, dim, spec.bath))], spec, big)
        _, pieces = occ.fragment(bath, gel)
        occ.synchronize()
        gel_tags = sorted({t for _, t in pieces[1]})
        cells = {"gel": gel_tags, "bath": sorted({t for _, t in pieces[0]} - set(gel_tags))}
    facets = classify_facets(gmsh, dim, cells, spec.symmetric, spec.bath is not None)
    add_groups(gmsh, dim, cells, facets, spec.groups)
    surface = facets["interface" if spec.bath is not None else "surface"]
    grade_from(gmsh, dim, surface, spec.interface_size, spec.bulk_size, spec.growth)
    if spec.quads:
        recombine(gmsh) if dim == 2 else subdivide(gmsh)
    gmsh.model.mesh.generate(dim)


def recombine(gmsh) -> None:
    """Quadrilaterals only (2D): Frontal-Delaunay triangles, then Blossom's full-quad
    recombination (every cell split into quads, which halves the sizes: the field's sizes
    are doubled first). Gmsh 4.8's Frontal-Delaunay for quads (algorithm 8) kills the
    process on these shapes."""
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.option.setNumber("Mesh.RecombineAll", 1)
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 3)
    gmsh.option.setNumber("Mesh.MeshSizeFactor", 2.0)


def subdivide(gmsh) -> None:
    """Hexahedra only (3D): every tetrahedron split into four hexahedra (Gmsh's subdivision;
    it halves the sizes, so the field's sizes are doubled first)."""
    gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 2)
    gmsh.option.setNumber("Mesh.MeshSizeFactor", 2.0)


def _box(occ, dim: int, sides: tuple) -> int:
    half = [s / 2 for s in sides]
    if dim == 2:
        return occ.addRectangle(-half[0], -half[1], 0.0, sides[0], sides[1])
    return occ.addBox(-half[0], -half[1], -half[2], *sides)


def _gel_solid(occ, spec: ShapeSpec) -> list:
    dim, a = spec.dim, extents(spec.shape, spec.dim, spec.gel)
    round_ = spec.shape in ("sphere", "cylinder")
    if dim == 2 and round_:
        return [(2, occ.addDisk(0.0, 0.0, 0.0, a[0] / 2, a[0] / 2))]
    if spec.shape == "sphere":
        return [(3, occ.addSphere(0.0, 0.0, 0.0, a[0] / 2))]
    if spec.shape == "cylinder":
        return [(3, occ.addCylinder(0.0, 0.0, -a[2] / 2, 0.0, 0.0, a[2], a[0] / 2))]
    return [(dim, _box(occ, dim, a))]


def _clip(occ, dimtags: list, spec: ShapeSpec, big: float) -> list:
    """``dimtags`` cut by the symmetry planes (the part at x_i >= 0 of the symmetric axes)."""
    if spec.symmetric == 0:
        return dimtags
    lo = [0.0 if i < spec.symmetric else -big for i in range(spec.dim)]
    sides = [big if i < spec.symmetric else 2 * big for i in range(spec.dim)]
    if spec.dim == 2:
        tool = occ.addRectangle(lo[0], lo[1], 0.0, *sides)
    else:
        tool = occ.addBox(*lo, *sides)
    out, _ = occ.intersect(dimtags, [(spec.dim, tool)])
    return out


def _on_symmetry_plane(gmsh, fdim: int, tag: int, symmetric: int, scale: float) -> bool:
    """Whether the facet entity lies on a plane x_i = 0 of a symmetric axis: its centre of mass
    and every corner there (OCC's bounding boxes are padded)."""
    corners = gmsh.model.getBoundary([(fdim, tag)], recursive=True)
    points = [gmsh.model.getValue(0, t, []) for _, t in corners] if fdim > 0 else []
    points.append(gmsh.model.occ.getCenterOfMass(fdim, tag))
    tol = 1e-9 * scale
    return any(all(abs(x[i]) < tol for x in points) for i in range(symmetric))


def classify_facets(gmsh, dim: int, cells: dict, symmetric: int, with_bath: bool) -> dict:
    """Facet entities by group: symmetry (on a symmetry plane), interface (between a gel and a
    bath cell entity) and outer (the bath's other boundary); the gel alone: surface."""
    fdim = dim - 1
    gel = set(cells["gel"])
    box = gmsh.model.getBoundingBox(-1, -1)
    scale = max(abs(v) for v in box)
    out: dict[str, list] = (
        {"interface": [], "outer": [], "symmetry": []}
        if with_bath
        else {
            "surface": [],
            "symmetry": [],
        }
    )
    for _, tag in gmsh.model.getEntities(fdim):
        up, _ = gmsh.model.getAdjacencies(fdim, tag)
        sides = {t in gel for t in up}
        if _on_symmetry_plane(gmsh, fdim, tag, symmetric, scale):
            out["symmetry"].append(tag)
        elif not with_bath:
            out["surface"].append(tag)
        elif sides == {True, False}:
            out["interface"].append(tag)
        elif sides == {False}:
            out["outer"].append(tag)
    return out


def add_groups(gmsh, dim: int, cells: dict, facets: dict, groups: dict) -> None:
    """The physical groups, each with its tag and its name."""
    for gdim, named in ((dim, cells), (dim - 1, facets)):
        for name, tags in named.items():
            if tags:
                tag = groups[name][0]
                gmsh.model.addPhysicalGroup(gdim, tags, tag)
                gmsh.model.setPhysicalName(gdim, tag, name)


def grade_from(gmsh, dim: int, surface: list, h0: float, hmax: float, growth: float) -> int:
    """The background size field: h0 on the facet entities ``surface``, growing linearly by
    (growth - 1) per unit distance up to hmax (a geometric progression of ratio ``growth``
    from cell to cell). Returns the field's tag."""
    field, mesh = gmsh.model.mesh.field, gmsh.model.mesh
    h0 = min(h0, hmax)
    dist = field.add("Distance")
    field.setNumbers(dist, {1: "PointsList", 2: "CurvesList", 3: "SurfacesList"}[dim], surface)
    box = gmsh.model.getBoundingBox(-1, -1)
    span = max(hi - lo for lo, hi in zip(box[:3], box[3:]))
    _sampling(field, dist, min(int(span / h0) + 20, 2000 if dim == 2 else 200))
    thr = field.add("Threshold")
    field.setNumber(thr, "InField", dist)
    field.setNumber(thr, "SizeMin", h0)
    field.setNumber(thr, "SizeMax", hmax)
    field.setNumber(thr, "DistMin", 0.0)
    field.setNumber(thr, "DistMax", max((hmax - h0) / (growth - 1), 1e-300))
    field.setAsBackgroundMesh(thr)
    for option in ("ExtendFromBoundary", "FromPoints", "FromCurvature"):
        gmsh.option.setNumber(f"Mesh.MeshSize{option}", 0)
    mesh.setSize(gmsh.model.getEntities(0), hmax)
    return thr


def _sampling(field, tag: int, n: int) -> None:
    """Points per curve (or per surface direction) of a Distance field: "Sampling" since Gmsh
    4.11, "NumPointsPerCurve" before (Debian 12's 4.8)."""
    try:
        field.setNumber(tag, "Sampling", n)
    except Exception:  # Gmsh 4.8: unknown option
        field.setNumber(tag, "NumPointsPerCurve", n)
