"""The user's own geometry: a Gmsh script (``geometry.geo``) or mesh (``geometry.mesh``) whose
physical groups are named (gel, bath, interface, outer, symmetry; ``scene_spec.MESH_GROUPS``)
or numbered with the same tags. Named groups take their tags here; further names (electrodes,
...) are kept with tags from ``scene_spec.FURTHER_GROUPS_FROM`` on; unnamed groups keep theirs.

A script is given the Debye grading of ``shapes.grade_from`` from its ``interface`` unless it
sets its own background field (``Background Field = ...``). The levels of the gel alone take
the gel part: the bath's groups dropped, the interface renamed ``surface``.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..scene_spec import FURTHER_GROUPS_FROM, GEL_ONLY_GROUPS, MESH_GROUPS, REQUIRED_GROUPS, SceneError

TAGS = {name: tag for name, (tag, _) in {**MESH_GROUPS, **GEL_ONLY_GROUPS}.items()}


def open_file(gmsh, key: str, path: str) -> None:
    """``gmsh.open`` the file; a file Gmsh rejects is a SceneError naming ``key``."""
    try:
        gmsh.open(str(path))
    except Exception as err:  # Gmsh raises a bare Exception with its first error
        first = str(err).splitlines()[0][:160] if str(err) else "Gmsh cannot read it"
        raise SceneError(f"{key}: Gmsh rejects {path} ({first})") from None


def standard_tags(gmsh, key: str) -> dict[str, int]:
    """Give the named physical groups of the current model their tags; {name: tag} of every
    named group afterwards."""
    model = gmsh.model
    found = [
        (dim, tag, model.getPhysicalName(dim, tag), list(model.getEntitiesForPhysicalGroup(dim, tag)))
        for dim, tag in model.getPhysicalGroups()
    ]
    model.removePhysicalGroups()
    for name in {name for _, _, name, _ in found if name}:
        model.removePhysicalName(name)  # (else Gmsh gives the name its old tag again)
    further, names, used = FURTHER_GROUPS_FROM, {}, {}
    for dim, tag, name, entities in found:
        if name in TAGS:
            new = TAGS[name]
        elif name:
            new, further = further, further + 1
        else:
            new = tag
        if (dim, new) in used:
            raise SceneError(
                f"{key}: physical groups {used[dim, new]!r} and {name or tag!r} would both be "
                f"group {new} of dimension {dim}; name each of gel, bath, interface, outer, "
                "symmetry once (or number them as in the scene reference)"
            )
        used[dim, new] = name or tag
        model.addPhysicalGroup(dim, entities, new)
        if name:
            model.setPhysicalName(dim, new, name)
            names[name] = new
    return names


def has_group(gmsh, name: str) -> bool:
    """Whether the current model has the standard group ``name`` (named or by its tag)."""
    return any(tag == TAGS[name] for _, tag in gmsh.model.getPhysicalGroups())


def check_script_groups(gmsh, key: str, path: str, symmetric: bool) -> None:
    """The script's required groups exist (by name or tag): gel, bath, interface, outer, and
    symmetry when the scene has symmetry planes."""
    need = REQUIRED_GROUPS + (("symmetry",) if symmetric else ())
    missing = [name for name in need if not has_group(gmsh, name)]
    if missing:
        raise SceneError(
            f"{key}: {path} has no physical group named {', '.join(missing)}; it needs "
            f"{', '.join(need)} (further names are kept)"
        )


def own_background_field(path: str) -> bool:
    """Whether the script sets its own background size field."""
    text = Path(path).read_text(errors="replace")
    return re.search(r"^\s*Background\s+Field\s*=", text, re.MULTILINE) is not None


def gel_part(gmsh, dim: int) -> None:
    """Keep the gel: the bath's cell entities and every entity outside the gel's closure
    removed (with their mesh, if any: dolfinx takes every node of the model), the interface
    renamed the gel's ``surface``."""
    model = gmsh.model
    gel = [(dim, t) for t in model.getEntitiesForPhysicalGroup(dim, TAGS["gel"])]
    keep = set(gel)
    for d in range(dim, 0, -1):  # the gel's closure: its facets, their edges, their corners
        keep |= set(model.getBoundary([e for e in keep if e[0] == d], False, False, False))
    interface = list(model.getEntitiesForPhysicalGroup(dim - 1, TAGS["interface"]))
    model.removePhysicalGroups([(dim, TAGS["bath"]), (dim - 1, TAGS["outer"]), (dim - 1, TAGS["interface"])])
    for name in ("bath", "outer", "interface"):
        model.removePhysicalName(name)
    for d in range(dim, -1, -1):
        drop = [e for e in model.getEntities(d) if e not in keep]
        if drop:
            model.removeEntities(drop)
    model.mesh.renumberNodes()  # (dolfinx needs the nodes numbered 1..n)
    model.mesh.renumberElements()
    if interface:
        model.addPhysicalGroup(dim - 1, interface, TAGS["surface"])
        model.setPhysicalName(dim - 1, TAGS["surface"], "surface")


def build_script(gmsh, scene, spec, domain: str) -> None:
    """Open, check and mesh ``geometry.geo``; ``spec`` gives the grading (a
    ``shapes.ShapeSpec``)."""
    from .shapes import grade_from

    key, path, dim = "geometry.geo", scene.geometry.geo, scene.geometry.dim
    open_file(gmsh, key, path)
    standard_tags(gmsh, key)
    check_script_groups(gmsh, key, path, spec.symmetric > 0)
    if gmsh.model.getDimension() != dim:
        raise SceneError(
            f"{key}: {path} is a {gmsh.model.getDimension()}D geometry, but geometry.dim = {dim}"
        )
    if not own_background_field(path):
        surface = list(gmsh.model.getEntitiesForPhysicalGroup(dim - 1, TAGS["interface"]))
        grade_from(gmsh, dim, surface, spec.interface_size, spec.bulk_size, spec.growth)
    if domain == "gel":
        gel_part(gmsh, dim)
    gmsh.model.mesh.generate(dim)


def open_mesh(gmsh, scene, domain: str) -> None:
    """Open ``geometry.mesh`` with its groups' standard tags (the gel part on a gel-only
    domain when the file has a bath)."""
    open_file(gmsh, "geometry.mesh", scene.geometry.mesh)
    standard_tags(gmsh, "geometry.mesh")
    if domain == "gel" and any(
        d == scene.geometry.dim and t == TAGS["bath"] for d, t in gmsh.model.getPhysicalGroups()
    ):
        gel_part(gmsh, scene.geometry.dim)


def group_names(gmsh) -> dict[str, int]:
    """{name: tag} of the current model's named physical groups."""
    return {
        gmsh.model.getPhysicalName(d, t): t
        for d, t in gmsh.model.getPhysicalGroups()
        if gmsh.model.getPhysicalName(d, t)
    }
