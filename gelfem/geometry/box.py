"""Gel-in-bath box in 1D/2D/3D as structured (transfinite) Gmsh blocks.

Every axis is cut at the gel/bath interface and, where the domain is longer than the graded
zone, where the geometric growth from the interface size h0 (ratio r) reaches the bulk size.
Graded blocks use Gmsh's geometric "Progression", so the first cell is h0 on *both* sides of the
interface at any size (PLATFORM.md: BoundaryLayer fields and isotropic refinement fail at the
Debye scale, transfinite blocks do not).

Physical groups: ``gel``, ``bath`` (cells), ``interface``, ``outer``, ``symmetry`` (facets).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product

import numpy as np

from ..theory.donnan import bath_concentrations, donnan_state
from ..units import debye_length

from ..scene_spec import MESH_GROUPS

GROUPS = {name: tag for name, (tag, _) in MESH_GROUPS.items()}
MEANING = {name: meaning for name, (_, meaning) in MESH_GROUPS.items()}


@dataclass(frozen=True)
class Segment:
    a: float  # start coordinate
    b: float  # end coordinate
    cells: int
    ratio: float  # geometric size ratio from a to b (cell k+1 / cell k)
    in_gel: bool


@dataclass(frozen=True)
class MeshSpec:
    dim: int
    axes: tuple[tuple[Segment, ...], ...]
    interface_size: float
    bulk_size: float
    growth: float
    debye: float  # smallest Debye length of the scene (m)
    cells_kind: str  # "simplex" or "quad"

    @property
    def cells(self) -> int:
        n = 1
        for axis in self.axes:
            n *= sum(s.cells for s in axis)
        return n * (
            math.factorial(self.dim)
            if self.cells_kind == "simplex" and self.dim == 3
            else 2
            if self.cells_kind == "simplex" and self.dim == 2
            else 1
        )

    @property
    def h_min(self) -> float:
        return min(_sizes(s).min() for axis in self.axes for s in axis)


def _sizes(seg: Segment) -> np.ndarray:
    k = np.arange(seg.cells)
    w = seg.ratio**k
    return (seg.b - seg.a) * w / w.sum()


def _graded(length: float, h0: float, r: float, hmax: float) -> list[tuple[float, int, float]]:
    """Pieces (length, cells, ratio) covering ``length`` from the interface outward."""
    if h0 >= hmax:
        n = max(1, math.ceil(length / hmax))
        return [(length, n, 1.0)]
    n_g = max(1, math.ceil(math.log(hmax / h0) / math.log(r)))
    l_g = h0 * (r**n_g - 1) / (r - 1)
    if l_g < length:
        rest = length - l_g
        pieces = [(l_g, n_g, r)]
        if rest > 0.1 * hmax:
            pieces.append((rest, max(1, math.ceil(rest / hmax)), 1.0))
        else:  # fold a sliver into the graded piece
            pieces = [(length, n_g, _ratio_for(length, h0, n_g))]
        return pieces
    # the whole length is graded: fewest cells with first size h0 and ratio <= r
    n = max(1, math.ceil(math.log(1 + length * (r - 1) / h0) / math.log(r)))
    return [(length, n, _ratio_for(length, h0, n))]


def _ratio_for(length: float, h0: float, n: int) -> float:
    """Ratio q with h0 (q^n - 1)/(q - 1) = length (q = 1 if uniform cells are already <= h0)."""
    if n * h0 >= length:
        return 1.0
    lo, hi = 1.0 + 1e-12, 10.0
    for _ in range(200):
        q = 0.5 * (lo + hi)
        try:
            covered = h0 * (q**n - 1) / (q - 1)
        except OverflowError:  # q^n beyond floats: far longer than ``length``
            covered = math.inf
        if covered > length:
            hi = q
        else:
            lo = q
    return 0.5 * (lo + hi)


def axis_intervals(
    half_bath: float, half_gel: float, symmetric: bool, h0: float, r: float, hmax: float
) -> tuple[Segment, ...]:
    """Segments of one axis, ordered by coordinate, graded towards |x| = half_gel."""
    segs = []
    # positive half: gel from 0 to g (graded towards g), bath from g to b (graded from g)
    gel_pieces = _graded(half_gel, h0, r, hmax)
    x = half_gel
    for length, n, q in gel_pieces:  # walk inward from the interface
        segs.append(Segment(x - length, x, n, 1.0 / q, True))
        x -= length
    segs.reverse()
    x = half_gel
    for length, n, q in _graded(half_bath - half_gel, h0, r, hmax):
        segs.append(Segment(x, x + length, n, q, False))
        x += length
    segs[0] = Segment(0.0, segs[0].b, segs[0].cells, segs[0].ratio, True)
    segs[-1] = Segment(segs[-1].a, half_bath, segs[-1].cells, segs[-1].ratio, False)
    if symmetric:
        return tuple(segs)
    mirrored = [Segment(-s.b, -s.a, s.cells, 1.0 / s.ratio, s.in_gel) for s in reversed(segs)]
    return tuple(mirrored + segs)


def smallest_debye(scene) -> float:
    """Smallest Debye length over bath and gel, before and after the bath change (m)."""
    p = scene.physics
    eps_r = p.relative_permittivity * p.permittivity_scaling
    z = [sp.z for sp in scene.species]
    out = []
    for salt in (scene.bath.salt_initial, scene.bath.salt):
        cb = bath_concentrations(scene.species, salt)
        if not (any(v > 0 for v in z) and any(v < 0 for v in z)):
            # a level without a potential (one species): the bath's ionic strength sets the
            # length only as a mesh scale, there is no Donnan state
            out.append(debye_length(0.5 * sum(v * v * c for v, c in zip(z, cb)), p.temperature, eps_r))
            continue
        st = donnan_state(
            z, cb, scene.gel.fixed_charge, temperature=p.temperature, relative_permittivity=eps_r
        )
        out += [st.debye_gel, st.debye_bath]
    return min(out)


# the gel's surface in a bath whose double layer is a jump (not resolved): cells graded
# from bulk_size / SURFACE_REFINEMENT there, for the diffusion layers on both sides
SURFACE_REFINEMENT = 8


def mesh_spec(scene) -> MeshSpec:
    """The gel-in-bath blocks of a scene: graded towards the gel's surface from
    ``geometry.interface_size`` (default: Debye/4 where the level resolves the double layer,
    bulk_size / SURFACE_REFINEMENT where it does not)."""
    from .. import levels

    g = scene.geometry
    debye = smallest_debye(scene)
    hmax0 = g.bulk_size if g.bulk_size is not None else min(g.gel) / 50
    resolved = debye / 4 if levels.compose(scene).resolves_debye else hmax0 / SURFACE_REFINEMENT
    h0 = g.interface_size if g.interface_size is not None else resolved
    hmax = g.bulk_size if g.bulk_size is not None else min(g.gel) / 50
    sym_axes = {"none": 0, "half": 1, "quarter": 2, "eighth": 3}[g.symmetry]
    axes = tuple(
        axis_intervals(b / 2, gl / 2, i < sym_axes, h0, g.growth, hmax)
        for i, (b, gl) in enumerate(zip(g.bath, g.gel))
    )
    kind = "simplex" if g.cells == "simplex" else "quad"
    return MeshSpec(g.dim, axes, h0, hmax, g.growth, debye, kind)


# ------------------------------------------------------------------ gmsh
def _step(idx: tuple, axis: int) -> tuple:
    """The block index one step along ``axis``."""
    return tuple(i + (1 if k == axis else 0) for k, i in enumerate(idx))


def _blocks(shape: tuple, along: tuple = ()) -> product:
    """Block corner indices of a grid of ``shape`` points, one fewer along the axes ``along``."""
    return product(*(range(n - (1 if k in along else 0)) for k, n in enumerate(shape)))


def _entities(spec: MeshSpec, geo) -> tuple[dict, dict, dict, dict, list]:
    """Points, lines, faces and volumes of the block grid (by block index), and the grid's
    coordinates per axis."""
    dim = spec.dim
    coords = [np.array([s.a for s in ax] + [ax[-1].b]) for ax in spec.axes]
    shape = tuple(len(c) for c in coords)
    pts = {
        idx: geo.addPoint(*([coords[d][idx[d]] for d in range(dim)] + [0.0] * (3 - dim)))
        for idx in _blocks(shape)
    }
    lines = {
        (d, idx): geo.addLine(pts[idx], pts[_step(idx, d)])
        for d in range(dim)
        for idx in _blocks(shape, (d,))
    }
    faces = {}
    for d1, d2 in [(0, 1), (0, 2), (1, 2)][: (0 if dim == 1 else 1 if dim == 2 else 3)]:
        for idx in _blocks(shape, (d1, d2)):
            e1, e2 = _step(idx, d1), _step(idx, d2)
            loop = geo.addCurveLoop([lines[(d1, idx)], lines[(d2, e1)], -lines[(d1, e2)], -lines[(d2, idx)]])
            faces[((d1, d2), idx)] = geo.addPlaneSurface([loop])
    vols = {}
    if dim == 3:
        for idx in _blocks(shape, (0, 1, 2)):
            fs = [
                faces[(pair, i)]
                for pair, k in (((0, 1), 2), ((0, 2), 1), ((1, 2), 0))
                for i in (idx, _step(idx, k))
            ]
            vols[idx] = geo.addVolume([geo.addSurfaceLoop(fs)])
    return pts, lines, faces, vols, coords


def _transfinite(spec: MeshSpec, mesh, lines: dict, faces: dict, vols: dict) -> None:
    """Every block structured: the axis segments' cells and progressions on its lines."""
    for (d, idx), tag in lines.items():
        seg = spec.axes[d][idx[d]]
        mesh.setTransfiniteCurve(tag, seg.cells + 1, "Progression", seg.ratio)
    for tag in faces.values():
        mesh.setTransfiniteSurface(tag)
        if spec.cells_kind == "quad":
            mesh.setRecombine(2, tag)
    for tag in vols.values():
        mesh.setTransfiniteVolume(tag)
        if spec.cells_kind == "quad":
            mesh.setRecombine(3, tag)


def _facet_groups(spec: MeshSpec, facets: dict, coords: list) -> dict[str, list]:
    """The facets of the block grid by group: interface, outer, symmetry."""
    groups: dict[str, list] = {"interface": [], "outer": [], "symmetry": []}
    for (normal, idx), tag in facets.items():
        # the facet lies on the plane coords[normal][idx[normal]]; neighbouring blocks differ
        k = idx[normal]
        axis = spec.axes[normal]
        left = axis[k - 1] if k > 0 else None
        right = axis[k] if k < len(axis) else None
        others_in_gel = all(spec.axes[d][idx[d]].in_gel for d in range(spec.dim) if d != normal)
        if left is None or right is None:
            groups["symmetry" if abs(coords[normal][k]) < 1e-300 else "outer"].append(tag)
        elif others_in_gel and left.in_gel != right.in_gel:
            groups["interface"].append(tag)
    return groups


def build_gel_in_bath(spec: MeshSpec, gmsh, name: str = "gel_in_bath") -> None:
    """Add the structured gel-in-bath model to an initialised ``gmsh`` and mesh it."""
    gmsh.model.add(name)
    geo = gmsh.model.geo
    dim = spec.dim
    pts, lines, faces, vols, coords = _entities(spec, geo)
    geo.synchronize()
    _transfinite(spec, gmsh.model.mesh, lines, faces, vols)
    cells = {
        1: {idx: t for (_, idx), t in lines.items()},
        2: {idx: t for (_, idx), t in faces.items()},
        3: vols,
    }[dim]
    kinds: dict[str, list] = {"gel": [], "bath": []}
    for idx, tag in cells.items():
        kinds["gel" if all(spec.axes[d][idx[d]].in_gel for d in range(dim)) else "bath"].append(tag)
    shape = tuple(len(c) for c in coords)
    groups = _facet_groups(spec, _facet_entities(dim, shape, pts, lines, faces), coords)
    for gdim, named in ((dim, kinds), (dim - 1, groups)):
        for name_, tags in named.items():
            if tags:
                gmsh.model.addPhysicalGroup(gdim, tags, GROUPS[name_])
                gmsh.model.setPhysicalName(gdim, GROUPS[name_], name_)
    gmsh.model.mesh.generate(dim)


def _facet_entities(dim, shape, pts, lines, faces):
    """{(normal axis, index of the facet's low corner): entity tag} for all facets of blocks."""
    out = {}
    if dim == 1:
        for idx, tag in pts.items():
            out[(0, idx[:1])] = tag
    elif dim == 2:
        for (d, idx), tag in lines.items():
            out[(1 - d, idx)] = tag
    else:
        normal_of = {(0, 1): 2, (0, 2): 1, (1, 2): 0}
        for (pair, idx), tag in faces.items():
            out[(normal_of[pair], idx)] = tag
    return out
