"""Checkpoints of a field run (an output hook), for ``gelfem run SCENE --out DIR --resume``.

``DIR/checkpoint.npz`` (the file format: ``gelfem.checkpoints``) holds the slab-start state
w1 (node coordinates and values of every field, gathered from all ranks), the time, the next
slab length, the slab count and the running totals, the history rows so far, what every
other hook needs to continue (``Output.checkpoint``: e.g. the profile snapshots of the
mechanics), and the scene it belongs to. It is written every ``output.checkpoint_every``
slabs (and after ``checkpoint_seconds`` of wall time). On resume the values are matched to
the nodes by their coordinates: the number of ranks may differ from the saving run's.
``gather_nodes`` / ``restore_nodes`` do that for any problem with ``W1``, ``w1`` and ``nf``
(the gel-only levels use them too).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mpi4py import MPI

from ... import checkpoints as files
from ...checkpoints import NAME, VERSION, Saved, Schedule, compare_scenes, scene_record  # noqa: F401
from ...scene import SceneError
from .hooks import Output


def _hook_key(i: int, hook, key: str) -> str:
    return f"hook{i}_{type(hook).__name__}__{key}"


def _groups(layout) -> list[list]:
    """The layout's fields grouped by element (fields of one element share their nodes)."""
    groups: dict = {}
    for f in layout.fields:
        groups.setdefault((f.family, f.degree), []).append(f)
    return list(groups.values())


def _keys(k: int) -> tuple[str, str]:
    return ("x", "w") if k == 0 else (f"x{k}", f"w{k}")


def gather_nodes(prob, comm) -> dict | None:
    """{"x": node coordinates, "w": values (nodes, components)} of w1 from every rank, on
    rank 0 (None on the others), one pair per element of the layout ("x1", "w1", ... for a
    second element). Collective."""
    out = {}
    for k, group in enumerate(_groups(prob.layout)):
        first = group[0].name
        n_own = prob.one.owned_nodes(first)
        x = np.ascontiguousarray(prob.one.coordinates(first)[:n_own])
        cols = [prob.one.values(prob.w1, f.name, owned=True).reshape(n_own, -1) for f in group]
        w = np.ascontiguousarray(np.column_stack(cols))
        xs, ws = comm.gather(x, root=0), comm.gather(w, root=0)
        if comm.rank == 0:
            kx, kw = _keys(k)
            out[kx], out[kw] = np.concatenate(xs), np.concatenate(ws)
    return out if comm.rank == 0 else None


def restore_nodes(prob, comm, arrays: dict, length: float) -> None:
    """Put saved nodal values into w1, matched by coordinates (any number of ranks); exit 2
    when the mesh or the fields differ (``length``: the mesh's scale, m)."""
    from scipy.spatial import cKDTree

    mismatch = SceneError(
        "--resume: the checkpoint's mesh or fields do not match this scene's (geometry.mesh changed?)"
    )
    for k, group in enumerate(_groups(prob.layout)):
        kx, kw = _keys(k)
        if kx not in arrays or kw not in arrays:
            raise mismatch
        first = group[0].name
        x_all = prob.one.coordinates(first)
        dist, idx = cKDTree(arrays[kx]).query(x_all)
        bad = comm.allreduce(int(np.sum(dist > 1e-9 * length)) if len(dist) else 0, op=MPI.SUM)
        w = arrays[kw]
        n_global = comm.allreduce(prob.one.owned_nodes(first), op=MPI.SUM)
        width = sum(f.components for f in group)
        if bad or w.ndim != 2 or w.shape[1] != width or len(w) != n_global:
            raise mismatch
        col = 0
        for f in group:
            vals = w[idx, col : col + f.components]
            prob.one.assign(prob.w1, f.name, vals if f.shape else vals[:, 0])
            col += f.components
    prob.w1.x.scatter_forward()


def write_collective(out: Path, comm, meta: dict, arrays: dict | None) -> None:
    """Rank 0 writes the checkpoint atomically; every rank waits for it (and raises with it
    when it cannot be written: ``outfile.OutputFailure``)."""
    from ... import outfile

    with outfile.writing(Path(out) / NAME, comm):
        if comm.rank == 0:
            files.write(out, meta, arrays)


def read(out: Path, scene, comm=MPI.COMM_WORLD) -> Saved:
    """The checkpoint of ``out`` on every rank (rank 0 reads); exit 2 (SceneError) when it is
    unreadable or its scene differs from ``scene`` (naming the key)."""
    data, err = None, None
    if comm.rank == 0:
        try:
            data = files.load(out)
        except SceneError as e:
            err = str(e)
    data, err = comm.bcast((data, err), root=0)
    if err:
        raise SceneError(err)
    return files.verify(data, scene)


def check(out: Path, scene) -> None:
    """Before any work (one rank): the checkpoint is readable and of this scene."""
    files.check(out, scene)


class Checkpoint(Output):
    """Saves the run every ``output.checkpoint_every`` slabs (and every
    ``checkpoint_seconds``); the runner calls ``save`` when a signal stops the run."""

    order = 200

    def start(self, run):
        self.schedule = Schedule(run.scene)

    def slab(self, run, st):
        if self.schedule.due(run.comm, st.slab, st.t):
            self.save(run, st)

    def interrupted(self, run, st):
        self.save(run, st)

    def save(self, run, st) -> None:
        """Collective: gather the state to rank 0, which writes ``checkpoint.npz`` atomically."""
        prob, comm = run.prob, run.comm
        arrays = gather_nodes(prob, comm)
        hooks = [(i, h, h.checkpoint(run)) for i, h in enumerate(run.hooks) if h is not self]
        meta = None
        if comm.rank == 0:
            meta = files.header(prob.scene, "field", comm.size)
            meta.update(
                {
                    "t": st.t,
                    "dt": st.next_dt,
                    "steps": st.slab,
                    "newton": run.newton,
                    "linear_solves": run.linear_solves,
                    "min_concentration": run.min_concentration,
                    "header": run.header,
                    "rows": files.plain_rows(run.rows),
                }
            )
            for i, h, extra in hooks:
                arrays.update({_hook_key(i, h, k): v for k, v in extra.items()})
        write_collective(run.out, comm, meta, arrays)
        self.schedule.saved()


def apply(run, saved: Saved) -> tuple[float, float, int]:
    """Put the saved state into the run (w1, counters, every hook's arrays); the stepper's
    ``start`` (t, next dt, slabs done)."""
    prob, comm, meta = run.prob, run.comm, saved.meta
    restore_nodes(prob, comm, saved.arrays, prob.data.length)
    run.t, run.steps = meta["t"], meta["steps"]
    run.newton, run.linear_solves = meta["newton"], meta["linear_solves"]
    run.min_concentration = meta["min_concentration"]
    for i, h in enumerate(run.hooks):
        prefix = _hook_key(i, h, "")
        mine = {k[len(prefix) :]: v for k, v in saved.arrays.items() if k.startswith(prefix)}
        h.resume(run, mine)
    return meta["t"], meta["dt"], meta["steps"]
