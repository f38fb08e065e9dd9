"""The gel alone (no bath) as structured Gmsh blocks, for the levels that prescribe the bath
through boundary values (electroneutral, porous-media).

The gel is the scene's gel box (``geometry.gel``, ``geometry.symmetry``); there is no Debye
grading. Cells are ``geometry.bulk_size`` (default: smallest gel side / 50); with
``geometry.interface_size`` given, they are graded from that size at the surface with
``geometry.growth`` (the same segments as the gel part of the gel-in-bath mesh).

Physical groups: ``gel`` (cells), ``surface`` (facets in contact with the bath), ``symmetry``.
It reuses ``box.build_gel_in_bath``: with no bath segment the box's outer facets are the gel's
surface, renamed here.
"""

from __future__ import annotations

from ..scene_spec import GEL_ONLY_GROUPS
from .box import MeshSpec, Segment, _graded, smallest_debye

GROUPS = {name: tag for name, (tag, _) in GEL_ONLY_GROUPS.items()}
MEANING = {name: meaning for name, (_, meaning) in GEL_ONLY_GROUPS.items()}


def gel_axis(half_gel: float, symmetric: bool, h0: float, r: float, hmax: float):
    """Segments of one gel axis (0..half_gel, or mirrored), graded towards the surface."""
    segs = []
    x = half_gel
    for length, n, q in _graded(half_gel, h0, r, hmax):
        segs.append(Segment(x - length, x, n, 1.0 / q, True))
        x -= length
    segs.reverse()
    segs[0] = Segment(0.0, segs[0].b, segs[0].cells, segs[0].ratio, True)
    if symmetric:
        return tuple(segs)
    mirrored = [Segment(-s.b, -s.a, s.cells, 1.0 / s.ratio, True) for s in reversed(segs)]
    return tuple(mirrored + segs)


def gel_mesh_spec(scene) -> MeshSpec:
    g = scene.geometry
    hmax = g.bulk_size if g.bulk_size is not None else min(g.gel) / 50
    h0 = g.interface_size if g.interface_size is not None else hmax
    sym_axes = {"none": 0, "half": 1, "quarter": 2, "eighth": 3}[g.symmetry]
    axes = tuple(gel_axis(gl / 2, i < sym_axes, min(h0, hmax), g.growth, hmax) for i, gl in enumerate(g.gel))
    kind = "simplex" if g.cells == "simplex" else "quad"
    return MeshSpec(g.dim, axes, min(h0, hmax), hmax, g.growth, smallest_debye(scene), kind)


def build_gel_only(spec: MeshSpec, gmsh, name: str = "gel") -> None:
    """Add the structured gel model to an initialised ``gmsh`` and mesh it."""
    from .box import build_gel_in_bath

    build_gel_in_bath(spec, gmsh, name)
    fdim = spec.dim - 1
    for dim, tag in gmsh.model.getPhysicalGroups():
        if dim == fdim and tag == GROUPS["surface"]:
            gmsh.model.setPhysicalName(fdim, tag, "surface")
