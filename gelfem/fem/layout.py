"""The layout of the unknowns: named fields, each with its own element, in temporal copies.

A block declares its fields (:class:`Field`: name, value shape, degree, family); the layout of
one temporal copy is their concatenation, and a slab of dG(q) holds q + 1 copies of it. The
layout is the only place that turns names into positions:

* ``Layout`` (no dolfinx) orders the fields and says which component is where;
* ``FieldSpace`` (dolfinx) is a function space of ``copies`` copies of a layout, built as one
  blocked Lagrange element when every field has the same element (the fast path: nodes carry
  all components, interleaved) or as a mixed element otherwise (e.g. a P2 displacement beside
  P1 pressures). Everything else asks it by name: ``split(u, j)["phi"]`` (UFL),
  ``values(u, "d", j)`` / ``assign(u, "d", arr, j)`` (numpy, local nodes incl. ghosts),
  ``sub(name, j, i)`` (a dolfinx sub-space for Dirichlet conditions), ``dofs(name, j)``
  (local dof indices, one row per node of the field).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property


@dataclass(frozen=True)
class Field:
    """One field of a block: ``shape`` () scalar or (n,) vector (a vector stays a vector for
    n = 1, e.g. the displacement in 1D); ``degree`` None takes ``numerics.degree``."""

    name: str
    shape: tuple[int, ...] = ()
    degree: int | None = None
    family: str = "Lagrange"

    @property
    def components(self) -> int:
        return self.shape[0] if self.shape else 1

    def resolved(self, degree: int) -> Field:
        return self if self.degree is not None else Field(self.name, self.shape, degree, self.family)


@dataclass(frozen=True)
class Layout:
    """Ordered fields of one temporal copy (degrees resolved)."""

    fields: tuple[Field, ...]

    def __post_init__(self) -> None:
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"field names must be unique, got {names}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def __contains__(self, name: str) -> bool:
        return name in self.names

    def field(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"no field {name!r} in the layout {self.names}")

    def is_vector(self, name: str) -> bool:
        return bool(self.field(name).shape)

    def components(self, name: str) -> int:
        return self.field(name).components

    @property
    def size(self) -> int:
        """Scalar components of one copy."""
        return sum(f.components for f in self.fields)

    @property
    def blocked(self) -> bool:
        """One element for every field: the fields are components of one blocked element."""
        return len({(f.family, f.degree) for f in self.fields}) <= 1

    def offset(self, name: str) -> int:
        """First component of ``name`` within one copy."""
        pos = 0
        for f in self.fields:
            if f.name == name:
                return pos
            pos += f.components
        raise KeyError(f"no field {name!r} in the layout {self.names}")

    def unrolled(self, names, copies: int) -> list[int]:
        """Unrolled component numbers (copy * size + offset + component) of the fields
        ``names`` in every one of ``copies`` temporal copies (field splits name them so)."""
        return [
            j * self.size + self.offset(n) + i
            for j in range(copies)
            for n in names
            for i in range(self.components(n))
        ]

    def index(self, name: str) -> int:
        """Position of ``name`` among the fields."""
        return self.names.index(name)

    def split(self, components) -> dict:
        """Name -> UFL expression of one copy given its scalar components (blocked path)."""
        import ufl

        out = {}
        for f in self.fields:
            a = self.offset(f.name)
            out[f.name] = (
                ufl.as_vector([components[a + i] for i in range(f.components)]) if f.shape else components[a]
            )
        return out


class FieldSpace:
    """A dolfinx function space of ``copies`` temporal copies of ``layout``."""

    def __init__(self, mesh, layout: Layout, copies: int = 1):
        from .. import compat

        self.mesh, self.layout, self.copies = mesh, layout, copies
        cell = compat.cell_name(mesh)
        if layout.blocked:
            f0 = layout.fields[0]
            self.V = compat.function_space(
                mesh, compat.fields_element(cell, f0.degree, layout.size * copies, f0.family)
            )
        else:
            els = [
                compat.element(f.family, cell, f.degree, f.shape)
                for _ in range(copies)
                for f in layout.fields
            ]
            self.V = compat.function_space(mesh, compat.mixed_element(els))

    # ------------------------------------------------------------------ UFL
    def split(self, u, copy: int = 0) -> dict:
        """Field name -> UFL component(s) of temporal copy ``copy`` of a Function or argument."""
        from .. import compat

        lay = self.layout
        if lay.blocked:
            n = lay.size
            return lay.split(compat.components(u)[copy * n : (copy + 1) * n])
        import ufl

        parts = ufl.split(u)
        k = len(lay.fields)
        return {f.name: parts[copy * k + i] for i, f in enumerate(lay.fields)}

    # ------------------------------------------------------------------ dolfinx
    def sub(self, name: str, copy: int = 0, component: int | None = None):
        """The sub-space of field ``name`` (component ``component`` of a vector) in ``copy``."""
        from .. import compat

        lay = self.layout
        if lay.blocked:
            k = copy * lay.size + lay.offset(name) + (component or 0)
            return compat.sub(self.V, k)
        space = self.V.sub(copy * len(lay.fields) + lay.index(name))
        return space if component is None else space.sub(component)

    def subs(self, name: str, copy: int = 0) -> list:
        """One sub-space per scalar component of ``name`` (Dirichlet conditions)."""
        if not self.layout.is_vector(name):
            return [self.sub(name, copy)]
        return [self.sub(name, copy, i) for i in range(self.layout.components(name))]

    @property
    def owned_dofs(self) -> int:
        """Owned entries of this space's local array."""
        im = self.V.dofmap.index_map
        return im.size_local * self.V.dofmap.index_map_bs

    @property
    def global_size(self) -> int:
        im = self.V.dofmap.index_map
        return im.size_global * self.V.dofmap.index_map_bs

    @cached_property
    def _maps(self) -> dict:
        """(name, copy) -> local dof indices, (nodes,) or (nodes, components), incl. ghosts."""
        import numpy as np

        from .. import compat

        lay, out = self.layout, {}
        if lay.blocked:
            im = self.V.dofmap.index_map
            nodes = np.arange(im.size_local + im.num_ghosts) * self.V.dofmap.index_map_bs
            for j in range(self.copies):
                for f in lay.fields:
                    a = j * lay.size + lay.offset(f.name)
                    cols = nodes[:, None] + np.arange(a, a + f.components)[None, :]
                    out[f.name, j] = cols if f.shape else cols[:, 0]
            return out
        for j in range(self.copies):
            for f in lay.fields:
                _, dofs = compat.sub_space_collapse(self.sub(f.name, j))
                dofs = np.asarray(dofs)
                out[f.name, j] = dofs.reshape(-1, f.components) if f.shape else dofs
        return out

    def dofs(self, name: str, copy: int = 0):
        return self._maps[name, copy]

    def owned_nodes(self, name: str) -> int:
        """Nodes of field ``name`` owned by this rank (the first rows of ``dofs``)."""
        dofs = self._maps[name, 0]
        first = dofs if dofs.ndim == 1 else dofs[:, 0]
        return int((first < self.owned_dofs).sum())

    def values(self, u, name: str, copy: int = 0, owned: bool = False):
        """Nodal values of ``name`` (a copy): (nodes,) or (nodes, components)."""
        dofs = self._maps[name, copy]
        if owned:
            dofs = dofs[: self.owned_nodes(name)]
        return u.x.array[dofs]

    def assign(self, u, name: str, values, copy: int = 0) -> None:
        """Nodal values of ``name`` in copy ``copy`` := ``values`` (broadcast; no scatter)."""
        u.x.array[self._maps[name, copy]] = values

    def coordinates(self, name: str):
        """Node coordinates (nodes, 3) of field ``name``, rows as ``dofs(name)``."""
        from .. import compat

        if self.layout.blocked:
            return compat.dof_coordinates(self.V)
        V, _ = compat.sub_space_collapse(self.sub(name, 0))
        return compat.dof_coordinates(V)  # one row per node (a vector's block)

    def component_dofs(self, k: int):
        """Owned global dofs of unrolled component ``k`` = copy * size + offset + c."""
        import numpy as np

        lay = self.layout
        copy, rest = divmod(k, lay.size)
        f = next(f for f in lay.fields if lay.offset(f.name) <= rest < lay.offset(f.name) + f.components)
        dofs = self._maps[f.name, copy]
        col = dofs if dofs.ndim == 1 else dofs[:, rest - lay.offset(f.name)]
        col = col[col < self.owned_dofs]
        start = self.V.dofmap.index_map.local_range[0] * self.V.dofmap.index_map_bs
        return np.asarray(col + start)

    def copy_values(self, u, src: int, dst: int, target=None, src_space=None) -> None:
        """Every field of copy ``src`` (of ``src_space`` and ``u``, default this space) into
        copy ``dst`` of ``target`` (default ``u``), nodes as they are (no scatter)."""
        src_space = src_space or self
        target = u if target is None else target
        for name in self.layout.names:
            target.x.array[self._maps[name, dst]] = u.x.array[src_space._maps[name, src]]
