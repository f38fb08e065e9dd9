"""The checkpoint file of a run directory, ``DIR/checkpoint.npz``, shared by every level that
can resume (``gelfem run SCENE --out DIR --resume``): the finite element levels
(``fem.output.checkpoint``, every finite element level) and the discrete elements
(``de.runner``). numpy only (no dolfinx, no MPI).

The file holds a JSON record ``meta`` (format version, the level's ``kind``, the scene as flat
``{"section.key": value}``, time, counters, history rows) and named numpy arrays. It is
written to a temporary file that is then renamed, so that a killed run always leaves the last
complete checkpoint.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .scene import SceneError

NAME = "checkpoint.npz"
VERSION = 2
IGNORED = ("source", "output.checkpoint_every", "output.checkpoint_seconds")  # may change


def scene_record(scene) -> dict:
    """The scene as flat ``{"section.key": value}`` (JSON types) for comparison."""
    flat = {}

    def walk(prefix, value):
        if dataclasses.is_dataclass(value):
            for f in dataclasses.fields(value):
                walk(f"{prefix}.{f.name}" if prefix else f.name, getattr(value, f.name))
        elif isinstance(value, (tuple, list)) and value and dataclasses.is_dataclass(value[0]):
            for i, v in enumerate(value):
                walk(f"{prefix}[{i}]", v)
        else:
            flat[prefix] = json.loads(json.dumps(value, default=str))

    walk("", scene)
    flat["species.count"] = len(scene.species)
    return {k: v for k, v in flat.items() if k not in IGNORED}


def _default(scene, key: str):
    """The dataclass default of ``section.key`` (a key added after a checkpoint was written
    holds it there); None when there is none."""
    section, _, name = key.partition(".")
    part = getattr(scene, section, None)
    if not dataclasses.is_dataclass(part):
        return None
    for f in dataclasses.fields(part):
        if f.name == name and f.default is not dataclasses.MISSING:
            return json.loads(json.dumps(f.default, default=str))
    return None


def compare_scenes(saved: dict, scene) -> None:
    now = scene_record(scene)
    for key in sorted(set(saved) | set(now)):
        was = saved[key] if key in saved else _default(scene, key)
        if was != now.get(key):
            raise SceneError(
                f"{key}: differs from the checkpoint's scene ({was!r} there, "
                f"{now.get(key)!r} now); --resume continues the same scene"
            )


def plain(v):
    """A history value as a JSON number."""
    return int(v) if isinstance(v, (int, np.integer)) else float(v)


def plain_rows(rows) -> list:
    return [[plain(v) for v in row] for row in rows]


def header(scene, kind: str, ranks: int = 1) -> dict:
    """The fields every checkpoint's ``meta`` starts with."""
    return {"version": VERSION, "kind": kind, "ranks": ranks, "scene": scene_record(scene)}


def write(out: Path, meta: dict, arrays: dict) -> Path:
    """Write ``out/checkpoint.npz`` atomically (one process: rank 0 of a parallel run); a
    write that fails (full disk: ``outfile.OutputFailure``) leaves the last checkpoint as it
    was and no temporary file."""
    from .outfile import writing

    path = Path(out) / NAME
    tmp = path.with_name(f"checkpoint.tmp{os.getpid()}")
    payload = dict(arrays)
    payload["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    buf = io.BytesIO()  # (numpy's zip writer, failing half way, would complain when collected)
    np.savez(buf, **payload)
    try:
        with writing(path):
            with open(tmp, "wb") as fh:
                fh.write(buf.getbuffer())
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


class Schedule:
    """When a checkpoint is due: every ``output.checkpoint_every`` slabs, or after
    ``checkpoint_seconds`` of wall time since the last one (rank 0's clock decides; such a
    resume is not exactly repeatable: the uninterrupted run kept its Jacobian there), never
    after the last slab. Collective."""

    def __init__(self, scene):
        self.scene, self.last = scene, time.perf_counter()

    def due(self, comm, slab: int, t: float) -> bool:
        """``comm``: the run's communicator (None: one process)."""
        o = self.scene.output
        going_on = t < self.scene.time.end * (1 - 1e-12)
        late = bool(o.checkpoint_seconds) and time.perf_counter() - self.last > o.checkpoint_seconds
        if o.checkpoint_seconds and comm is not None and comm.size > 1:
            late = comm.bcast(late, root=0)  # the same on every rank
        return going_on and ((o.checkpoint_every and slab % o.checkpoint_every == 0) or late)

    def saved(self) -> None:
        self.last = time.perf_counter()


@dataclass
class Saved:
    meta: dict
    arrays: dict


def load(out: Path) -> Saved:
    """Read ``out/checkpoint.npz``; exit 2 (SceneError) when it is not a readable checkpoint
    of this format."""
    try:
        with np.load(Path(out) / NAME) as z:
            arrays = {k: z[k] for k in z.files}
        saved = Saved(json.loads(bytes(arrays.pop("meta")).decode()), arrays)
        if not isinstance(saved.meta, dict):
            raise ValueError("its meta data is not a table")
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:  # a cut file: BadZipFile
        raise SceneError(f"--resume: {Path(out) / NAME} is not a readable checkpoint ({e})") from None
    if saved.meta.get("version") != VERSION:
        raise SceneError(f"--resume: checkpoint version {saved.meta.get('version')} is not {VERSION}")
    return saved


def verify(saved: Saved, scene) -> Saved:
    """The checkpoint is whole (``check_meta``) and belongs to ``scene`` (exit 2 naming the
    first key that differs)."""
    check_meta(saved, scene)
    compare_scenes(saved.meta["scene"], scene)
    return saved


# what each kind of checkpoint holds besides version, kind, ranks, scene, t, steps and rows:
# meta keys -> "count" (integer >= 0), "positive" (finite > 0), "number" (not NaN), "names"
# (a list of strings), "times" (a table of numbers); arrays (2D, finite) by name
KINDS = {
    "field": (
        {
            "dt": "positive",
            "newton": "count",
            "linear_solves": "count",
            "min_concentration": "number",
            "header": "names",
        },
        ("x", "w"),
    ),
    "gel-only": (
        {"dt": "positive", "newton": "count", "linear_solves": "count", "min_concentration": "number"},
        ("x", "w"),
    ),
    "discrete-element": (
        {"energy": "number", "mechanical_steps": "count", "coupling_iterations": "count", "snaps": "times"},
        tuple(f"chem_{n}" for n in ("c", "phi", "c_fixed", "volume"))
        + tuple(f"state_{n}" for n in ("x", "theta", "v", "w", "F", "M")),
    ),
}


DESCRIBE = {
    "count": "an integer >= 0",
    "positive": "a finite number > 0",
    "number": "a number",
    "names": "a list of names",
    "times": "a table of times",
}


def _bad(what: str) -> SceneError:
    return SceneError(f"--resume: {NAME} is damaged: {what}; run again without --resume")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_value(key: str, v, kind: str) -> None:
    ok = {
        "count": lambda: isinstance(v, int) and not isinstance(v, bool) and v >= 0,
        "positive": lambda: _number(v) and math.isfinite(v) and v > 0,
        "number": lambda: _number(v) and not math.isnan(v),
        "names": lambda: isinstance(v, list) and all(isinstance(x, str) for x in v),
        "times": lambda: isinstance(v, dict) and all(k.isdigit() and _number(x) for k, x in v.items()),
    }[kind]()
    if not ok:
        raise _bad(f"{key} = {str(v)[:40]} is not {DESCRIBE[kind]}")


def _check_rows(meta: dict) -> None:
    rows, steps = meta.get("rows"), meta.get("steps")
    _check_value("steps", steps, "count")
    if not isinstance(rows, list) or not all(
        isinstance(r, list) and r and all(map(_number, r)) for r in rows
    ):
        raise _bad("rows are not a table of numbers")
    if len(rows) != steps + 1 or len({len(r) for r in rows}) > 1:
        raise _bad(f"{len(rows)} history rows of unequal or wrong length for {steps} steps")
    if "header" in meta and isinstance(meta["header"], list) and len(meta["header"]) != len(rows[0]):
        raise _bad(f"{len(meta['header'])} history columns named for rows of {len(rows[0])}")
    if rows[-1][0] != meta["t"]:
        raise _bad(f"t = {meta['t']!r} is not the last history row's time ({rows[-1][0]!r})")


def check_meta(saved: Saved, scene) -> None:
    """Every field of a checkpoint's metadata of the right type and range (t finite and in
    [0, time.end]: a signal after the last step saves t = end), its history rows numeric
    and one per step, its arrays present, 2D and finite: exit 2 naming what is wrong."""
    meta = saved.meta
    if not isinstance(meta.get("kind"), str) or meta["kind"] not in KINDS:
        raise _bad(f"kind {str(meta.get('kind'))[:30]!r} is not one of {', '.join(KINDS)}")
    if not isinstance(meta.get("scene"), dict):
        raise _bad("its scene is missing or not a table")
    _check_value("ranks", meta.get("ranks"), "count")
    t, end = meta.get("t"), scene.time.end
    if not (_number(t) and math.isfinite(t) and 0 <= t <= end):
        raise _bad(f"t = {str(t)[:30]} is not a time in [0, time.end = {end:g} s]")
    _check_rows(meta)
    keys, arrays = KINDS[meta["kind"]]
    for key, what in keys.items():
        _check_value(key, meta.get(key), what)
    snaps = (
        [f"snap{j}_{n}" for j in meta.get("snaps", {}) for n in ("x", "c", "cA")] if "snaps" in keys else []
    )
    for name in (*arrays, *snaps):
        a = saved.arrays.get(name)
        if a is None or a.ndim not in (1, 2) or a.dtype.kind not in "fiu" or not np.all(np.isfinite(a)):
            raise _bad(f"array {name} is missing or not finite numbers")


def check(out: Path, scene) -> None:
    """Before any work (one process): the checkpoint is readable and of this scene."""
    verify(load(out), scene)
