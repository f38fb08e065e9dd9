"""What runs in one process can share: meshes, problems and their compiled solvers.

A ``Workspace`` (the Python API keeps one) caches meshes by their spec and domain, problems by
the scene values their forms depend on (everything but bath.salt, the time stepping besides
the scheme, and the outputs), and each problem's compiled solvers and forms. The last
``KEEP_PROBLEMS`` problems used are kept (and the meshes they stand on).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from . import problem as pr
from .mesh import SceneMesh, load_mesh, mesh_key

if TYPE_CHECKING:
    from ..scene import Scene

# problems one process keeps (each with its solvers: ~18 entries in PETSc's options
# database, which holds 512 at most on Debian 12's PETSc: the test suite's process overflowed it)
KEEP_PROBLEMS = 8


def release(memo: dict) -> None:
    """Destroy a problem's kept solvers (their PETSc objects and options)."""
    for v in memo.values():
        obj = v[0] if isinstance(v, tuple) else v
        if hasattr(obj, "destroy"):
            obj.destroy()
    memo.clear()


# problems of runs that stopped on an error: kept alive and never reused or destroyed (a solve
# that an exception left mid-way may hold PETSc objects in a state their destroy aborts on)
_SET_ASIDE: list = []


class Workspace:
    def __init__(self) -> None:
        self.meshes: dict = {}
        self.problems: dict = {}
        self.last = None  # the key of the problem handed out last

    def set_aside_last(self) -> None:
        """The last run stopped on an error: its problem is not reused (nor destroyed)."""
        if self.last in self.problems:
            prob, memo = self.problems.pop(self.last)
            for v in memo.values():
                obj = v[0] if isinstance(v, tuple) else v
                if hasattr(obj, "forget_options"):
                    obj.forget_options()
            _SET_ASIDE.append((prob, memo))
        self.last = None

    def mesh(self, scene: Scene, comm, domain: str) -> SceneMesh:
        key = (comm.size, mesh_key(scene, domain))
        if key not in self.meshes:
            self.meshes[key] = load_mesh(scene, comm, domain)
        return self.meshes[key]

    @staticmethod
    def _form_key(scene):
        from ..scene import Output, Time

        return replace(
            scene,
            bath=replace(scene.bath, salt=scene.bath.salt_initial),
            time=Time(scheme=scene.time.scheme),
            output=Output(),
            source="",
        )

    def _evict(self, key, keep_mesh: int) -> None:
        """Drop a problem (destroying its solvers) and its mesh if nothing else uses it."""
        _, memo = self.problems.pop(key)
        release(memo)
        mesh_id = key[0]
        if mesh_id != keep_mesh and all(k[0] != mesh_id for k in self.problems):
            self.meshes = {mk: m for mk, m in self.meshes.items() if id(m) != mesh_id}

    def problem(self, scene: Scene, smesh: SceneMesh) -> tuple[pr.Problem, dict]:
        """(problem, memo): memo holds its kept solvers and compiled forms."""
        key = (id(smesh), self._form_key(scene))
        if key in self.problems:
            self.problems[key] = self.problems.pop(key)  # the most recent last
        else:
            while len(self.problems) >= KEEP_PROBLEMS:
                self._evict(next(iter(self.problems)), id(smesh))
            self.problems[key] = (pr.build(scene, smesh), {})
        self.last = key
        prob, memo = self.problems[key]
        if prob.scene is not scene:  # same forms, other salt/time/output: a new record
            prob = replace(prob, scene=scene)
        return prob, memo
