"""Checkpoints of a field run, for ``gelfem run SCENE --out DIR --resume``.

``DIR/checkpoint.npz`` holds the slab-start state w1 (node coordinates and values of every
field, gathered from all ranks), the time, the next slab length, the slab count and the
running totals, the history rows so far (and the profile snapshots of the mechanical
model), and the scene it belongs to. It is written to a temporary file and renamed, so a
killed run always leaves the last complete checkpoint. On resume the values are matched to
the nodes by their coordinates, so the number of ranks may differ from the saving run's.
"""
from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
from mpi4py import MPI

from ..scene import SceneError

NAME = "checkpoint.npz"
VERSION = 1
IGNORED = ("source", "output.checkpoint_every", "output.checkpoint_seconds")   # may change between saving and resuming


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
            raise SceneError(f"{key}: differs from the checkpoint's scene ({saved.get(key)!r} "
                             f"there, {now.get(key)!r} now); --resume continues the same scene")


def _owned(prob):
    n_own = prob.W1.dofmap.index_map.size_local
    x = prob.W1.tabulate_dof_coordinates()[:n_own]
    w = prob.w1.x.array.reshape(-1, prob.nf)[:n_own]
    return x, w


def save(out: Path, prob, state: dict, snapshots=None, comm=MPI.COMM_WORLD) -> None:
    """Collective: gather the state to rank 0, which writes ``out/checkpoint.npz`` atomically."""
    x, w = _owned(prob)
    xs = comm.gather(np.ascontiguousarray(x), root=0)
    ws = comm.gather(np.ascontiguousarray(w), root=0)
    if comm.rank == 0:
        meta = dict(state, version=VERSION, ranks=comm.size,
                    scene=scene_record(prob.scene))
        arrays = {"x": np.concatenate(xs), "w": np.concatenate(ws),
                  "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}
        for i, (t, arr) in enumerate(snapshots or ()):
            arrays[f"snapshot_{i}"] = arr
            arrays[f"snapshot_t_{i}"] = np.array([t])
        path = Path(out) / NAME
        tmp = path.with_name(f"checkpoint.tmp{os.getpid()}")
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    comm.barrier()


def read_meta(out: Path, comm=MPI.COMM_WORLD):
    """(meta dict, arrays) from rank 0's reading, on every rank; SceneError if unreadable."""
    data, err = None, None
    if comm.rank == 0:
        try:
            with np.load(Path(out) / NAME) as z:
                data = {k: z[k] for k in z.files}
            meta = json.loads(bytes(data.pop("meta")).decode())
            data = (meta, data)
        except (OSError, ValueError, KeyError) as e:
            err = f"--resume: {Path(out) / NAME} is not a readable checkpoint ({e})"
    data, err = comm.bcast((data, err), root=0)
    if err:
        raise SceneError(err)
    return data


def restore(out: Path, prob, comm=MPI.COMM_WORLD) -> tuple[dict, list]:
    """Put the checkpoint's state into prob.w1; (state, profile snapshots). Exit 2 when the
    scene differs from the checkpoint's (naming the key) or the mesh does not match."""
    meta, arrays = read_meta(out, comm)
    if meta.get("version") != VERSION:
        raise SceneError(f"--resume: checkpoint version {meta.get('version')} is not {VERSION}")
    compare_scenes(meta["scene"], prob.scene)
    from scipy.spatial import cKDTree
    x_all = prob.W1.tabulate_dof_coordinates()
    tree = cKDTree(arrays["x"])
    dist, idx = tree.query(x_all)
    tol = 1e-9 * prob.data.length
    bad = int(np.sum(dist > tol)) if len(dist) else 0
    bad = comm.allreduce(bad, op=MPI.SUM)
    w = arrays["w"]
    if bad or w.shape[1] != prob.nf or len(w) != prob.W1.dofmap.index_map.size_global:
        raise SceneError("--resume: the checkpoint's mesh or fields do not match this scene's "
                         "(geometry.mesh changed?)")
    prob.w1.x.array.reshape(-1, prob.nf)[:] = w[idx]
    prob.w1.x.scatter_forward()
    n = sum(1 for k in arrays if k.startswith("snapshot_t_"))
    snaps = [(float(arrays[f"snapshot_t_{i}"][0]), arrays[f"snapshot_{i}"]) for i in range(n)]
    state = {k: v for k, v in meta.items() if k not in ("scene", "version")}
    return state, snaps
