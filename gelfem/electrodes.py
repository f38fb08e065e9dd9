"""``[[electrodes]]`` of a scene: parsing and validation (no dolfinx). The physics is the
block ``gelfem.fem.blocks.electrodes``; the waveforms are ``gelfem.waveforms``."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import fields

from .scene_spec import Electrode, SceneError

FACE_NAMES = {1: ("x-", "x+"), 2: ("x-", "x+", "y-", "y+"), 3: ("x-", "x+", "y-", "y+", "z-", "z+")}
CUT_AXES = {"none": 0, "half": 1, "quarter": 2, "eighth": 3}  # geometry.symmetry: planes x, y, z = 0
REQUIRED = {"ramp": "ramp_time", "sine": "frequency", "table": "table"}


def label(e: Electrode, k: int) -> str:
    """The electrode's name in history.csv and summary.json."""
    return e.name if e.name is not None else f"electrode{k}"


def table_points(key: str, value) -> tuple[tuple[float, float], ...]:
    """A list of [t, value] pairs (numbers), as a tuple of pairs."""
    ok = isinstance(value, (list, tuple)) and all(
        isinstance(p, (list, tuple))
        and len(p) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
        for p in value
    )
    if not ok:
        shown = repr(value) if len(repr(value)) < 60 else repr(value)[:57] + "..."
        raise SceneError(f"{key}: must be a list of [t, value] pairs of numbers, got {shown}")
    return tuple((float(t), float(v)) for t, v in value)


def parse_electrodes(value, section: Callable) -> tuple[Electrode, ...]:
    """``[[electrodes]]`` tables -> Electrode records (``section``: the scene's parser of a
    table against its dataclass, SceneError naming the key)."""
    if not isinstance(value, list):
        raise SceneError("electrodes: must be an array of [[electrodes]] tables")
    out = []
    for i, table in enumerate(value):
        if not isinstance(table, dict):
            raise SceneError(f"electrodes[{i}]: must be a table with boundary and kind")
        for name in ("boundary", "kind"):
            if name not in table:
                raise SceneError(f"electrodes[{i}].{name}: missing; each electrode needs boundary and kind")
        out.append(section(f"electrodes[{i}]", Electrode, table))
    return tuple(out)


def _check_boundary(key: str, e: Electrode, g) -> None:
    if g.geo is not None or g.mesh is not None:
        return  # a named group of the user's mesh: checked when it is meshed
    faces = FACE_NAMES[g.dim]
    if e.boundary not in faces:
        raise SceneError(
            f"{key}.boundary: {e.boundary!r} is not an outer face of the {g.dim}D bath; allowed: "
            f"{', '.join(faces)} (or a named group of a geometry.geo script)"
        )
    axis = "xyz".index(e.boundary[0])
    if e.boundary[1] == "-" and axis < CUT_AXES[g.symmetry]:
        raise SceneError(
            f"{key}.boundary: {e.boundary!r} is a symmetry plane with geometry.symmetry = "
            f"{g.symmetry!r}; use geometry.symmetry = \"none\" (or an uncut face)"
        )


def _check_waveform(key: str, e: Electrode) -> None:
    from .waveforms import WAVEFORMS

    if e.waveform not in WAVEFORMS:
        raise SceneError(f"{key}.waveform: {e.waveform!r} is not known; allowed: {', '.join(WAVEFORMS)}")
    need = REQUIRED.get(e.waveform)
    if need is not None and not getattr(e, need):
        raise SceneError(f"{key}.{need}: required with waveform = {e.waveform!r}")
    pts = e.table
    if e.waveform == "table":
        ts = [t for t, _ in pts]
        if len(pts) < 2 or ts[0] < 0 or any(b <= a for a, b in zip(ts, ts[1:])):
            raise SceneError(f"{key}.table: needs at least 2 points [t, value], t >= 0 increasing")
    for f in fields(Electrode):
        lo_hi = f.metadata.get("bounds")
        v = getattr(e, f.name)
        if lo_hi is not None and v is not None and not (lo_hi[0] <= v <= lo_hi[1]):
            raise SceneError(
                f"{key}.{f.name}: must be in [{lo_hi[0]:g}, {lo_hi[1]:g}] {f.metadata['unit']}, got {v!r}"
            )


def _check_one(key: str, e: Electrode, s) -> None:
    from .scene_spec import ELECTRODE_KINDS

    if e.kind not in ELECTRODE_KINDS:
        raise SceneError(f"{key}.kind: {e.kind!r} is not known; allowed: {', '.join(ELECTRODE_KINDS)}")
    _check_boundary(key, e, s.geometry)
    _check_waveform(key, e)
    if e.name is not None and not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]{0,15}", e.name):
        raise SceneError(f"{key}.name: {e.name!r} is not allowed; 1-16 letters, digits, _ or -")


def takes_electrodes(level) -> bool:
    """Whether a level, as registered or with one of its options' choices, takes electrodes."""
    return _has_electrodes(level.blocks) or _on_mesh_takes(level)


def _has_electrodes(blocks) -> bool:
    return any(getattr(b, "takes_electrodes", False) for b in blocks)


def _on_mesh_takes(level) -> bool:
    return any(_has_electrodes(v.blocks) for v in level.options.get("bath.transport", {}).values())


def _check_level(s) -> None:
    from . import levels

    level = levels.get(s.model).composed(s)
    if level.chooser:
        return  # auto: its candidates are checked with this (gelfem.auto)
    if _has_electrodes(level.blocks):
        if s.numerics.coupling != "monolithic":
            raise SceneError(
                'numerics.coupling: electrodes need "monolithic" (the staggered stepper has none)'
            )
        return
    if _on_mesh_takes(levels.get(s.model)):
        transport = s.bath.transport or next(iter(levels.get(s.model).options["bath.transport"]))
        raise SceneError(
            f"bath.transport: {transport!r} cannot take electrodes on model = {s.model!r} "
            '(a stirred bath has no field between the electrode and the gel); allowed: "diffusion" '
            "(the bath at rest on the mesh, reversible electrodes)"
        )
    takes = [lv.name for lv in levels.by_cost(takes_electrodes)]
    if level.domain == "gel":
        why = "its domain is the gel alone, without the bath they sit in"
    else:
        why = "no block of it does"
    raise SceneError(
        f"electrodes: model = {s.model!r} cannot take electrodes ({why}); the levels that take "
        f"them: {', '.join(takes)} (the electroneutral ones with bath.transport = \"diffusion\")"
    )


def _check_reference(s) -> None:
    """The potential needs a reference: a face left to the far bath or a blocking electrode."""
    g = s.geometry
    if g.geo is not None or g.mesh is not None or any(e.kind == "blocking" for e in s.electrodes):
        return
    cut = CUT_AXES[g.symmetry]
    faces = {f for f in FACE_NAMES[g.dim] if not (f[1] == "-" and "xyz".index(f[0]) < cut)}
    if faces <= {e.boundary for e in s.electrodes}:
        raise SceneError(
            "electrodes: every outer face is a reversible electrode, so the potential has no "
            "reference; leave a face to the far bath (psi = 0 there) or make one blocking"
        )


def validate_electrodes(s) -> None:
    if not s.electrodes:
        return
    for k, e in enumerate(s.electrodes):
        _check_one(f"electrodes[{k}]", e, s)
    names = [label(e, k) for k, e in enumerate(s.electrodes)]
    if len(set(names)) < len(names):
        raise SceneError(f"electrodes.name: names must be unique, got {names}")
    bounds = [e.boundary for e in s.electrodes]
    if len(set(bounds)) < len(bounds):
        raise SceneError(f"electrodes.boundary: one electrode per boundary, got {bounds}")
    _check_level(s)
    _check_reference(s)
