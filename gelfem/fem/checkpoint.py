"""Checkpoints of a field run (an output hook), for ``gelfem run SCENE --out DIR --resume``.

``DIR/checkpoint.npz`` holds the slab-start state w1 (node coordinates and values of every
field, gathered from all ranks), the time, the next slab length, the slab count and the
running totals, the history rows so far, what every other hook needs to continue
(``Output.checkpoint``: e.g. the profile snapshots of the mechanics), and the scene it
belongs to. It is written every ``output.checkpoint_every`` slabs (and after
``checkpoint_seconds`` of wall time) to a temporary file that is then renamed, so that a
killed run always leaves the last complete checkpoint. On resume the values are matched to
the nodes by their coordinates: the number of ranks may differ from the saving run's.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

from ..scene import SceneError
from .outputs import Output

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


def compare_scenes(saved: dict, scene) -> None:
    now = scene_record(scene)
    for key in sorted(set(saved) | set(now)):
        if saved.get(key) != now.get(key):
            raise SceneError(
                f"{key}: differs from the checkpoint's scene ({saved.get(key)!r} there, "
                f"{now.get(key)!r} now); --resume continues the same scene"
            )


def _plain(v):
    """A history value as a JSON number."""
    return int(v) if isinstance(v, (int, np.integer)) else float(v)


def _hook_key(i: int, hook, key: str) -> str:
    return f"hook{i}_{type(hook).__name__}__{key}"


class Checkpoint(Output):
    """Saves the run every ``output.checkpoint_every`` slabs (and every
    ``checkpoint_seconds``); the runner calls ``save`` when a signal stops the run."""

    order = 200

    def start(self, run):
        self.last = time.perf_counter()

    def slab(self, run, st):
        o = run.scene.output
        going_on = st.t < run.scene.time.end * (1 - 1e-12)
        # by wall time too (rank 0's clock decides; such a resume is not exactly repeatable:
        # the uninterrupted run kept its Jacobian there)
        late = bool(o.checkpoint_seconds) and run.comm.bcast(
            time.perf_counter() - self.last > o.checkpoint_seconds, root=0
        )
        if going_on and ((o.checkpoint_every and st.slab % o.checkpoint_every == 0) or late):
            self.save(run, st)

    def save(self, run, st) -> None:
        """Collective: gather the state to rank 0, which writes ``checkpoint.npz`` atomically."""
        prob, comm = run.prob, run.comm
        n_own = prob.W1.dofmap.index_map.size_local
        x = np.ascontiguousarray(prob.W1.tabulate_dof_coordinates()[:n_own])
        w = np.ascontiguousarray(prob.w1.x.array.reshape(-1, prob.nf)[:n_own])
        xs, ws = comm.gather(x, root=0), comm.gather(w, root=0)
        hooks = [(i, h, h.checkpoint(run)) for i, h in enumerate(run.hooks) if h is not self]
        if comm.rank == 0:
            meta = {
                "version": VERSION,
                "ranks": comm.size,
                "scene": scene_record(prob.scene),
                "t": st.t,
                "dt": st.next_dt,
                "steps": st.slab,
                "newton": run.newton,
                "linear_solves": run.linear_solves,
                "min_concentration": run.min_concentration,
                "header": run.header,
                "rows": [[_plain(v) for v in row] for row in run.rows],
            }
            arrays = {
                "x": np.concatenate(xs),
                "w": np.concatenate(ws),
                "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
            }
            for i, h, extra in hooks:
                arrays.update({_hook_key(i, h, k): v for k, v in extra.items()})
            path = run.out / NAME
            tmp = path.with_name(f"checkpoint.tmp{os.getpid()}")
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        comm.barrier()
        self.last = time.perf_counter()


@dataclass
class Saved:
    meta: dict
    arrays: dict


def check(out: Path, scene) -> None:
    """Before any work (one rank): the checkpoint is readable and of this scene."""
    read(out, scene, MPI.COMM_SELF)


def read(out: Path, scene, comm=MPI.COMM_WORLD) -> Saved:
    """The checkpoint of ``out`` on every rank (rank 0 reads); exit 2 (SceneError) when it is
    unreadable or its scene differs from ``scene`` (naming the key)."""
    data, err = None, None
    if comm.rank == 0:
        try:
            with np.load(Path(out) / NAME) as z:
                arrays = {k: z[k] for k in z.files}
            data = Saved(json.loads(bytes(arrays.pop("meta")).decode()), arrays)
        except (OSError, ValueError, KeyError) as e:
            err = f"--resume: {Path(out) / NAME} is not a readable checkpoint ({e})"
    data, err = comm.bcast((data, err), root=0)
    if err:
        raise SceneError(err)
    if data.meta.get("version") != VERSION:
        raise SceneError(f"--resume: checkpoint version {data.meta.get('version')} is not {VERSION}")
    compare_scenes(data.meta["scene"], scene)
    return data


def apply(run, saved: Saved) -> tuple[float, float, int]:
    """Put the saved state into the run (w1, counters, every hook's arrays); the stepper's
    ``start`` (t, next dt, slabs done)."""
    from scipy.spatial import cKDTree

    prob, comm, meta = run.prob, run.comm, saved.meta
    x_all = prob.W1.tabulate_dof_coordinates()
    dist, idx = cKDTree(saved.arrays["x"]).query(x_all)
    tol = 1e-9 * prob.data.length
    bad = comm.allreduce(int(np.sum(dist > tol)) if len(dist) else 0, op=MPI.SUM)
    w = saved.arrays["w"]
    if bad or w.shape[1] != prob.nf or len(w) != prob.W1.dofmap.index_map.size_global:
        raise SceneError(
            "--resume: the checkpoint's mesh or fields do not match this scene's (geometry.mesh changed?)"
        )
    prob.w1.x.array.reshape(-1, prob.nf)[:] = w[idx]
    prob.w1.x.scatter_forward()
    run.t, run.steps = meta["t"], meta["steps"]
    run.newton, run.linear_solves = meta["newton"], meta["linear_solves"]
    run.min_concentration = meta["min_concentration"]
    for i, h in enumerate(run.hooks):
        prefix = _hook_key(i, h, "")
        mine = {k[len(prefix) :]: v for k, v in saved.arrays.items() if k.startswith(prefix)}
        h.resume(run, mine)
    return meta["t"], meta["dt"], meta["steps"]
