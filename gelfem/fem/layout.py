"""The layout of the mixed space: named fields in one blocked Lagrange element.

The only place that turns field names into component positions. Everything else asks by
name: ``layout.split(U)["phi"]`` (UFL), ``layout.take(arr, "d")`` (numpy columns).
No dolfinx here (ufl is imported when a split is asked for).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Layout:
    """Ordered fields of one temporal copy: (name, 1) a scalar, (name, (n,)) a vector of n
    components (a vector stays a vector for n = 1, e.g. the displacement in 1D)."""

    fields: tuple[tuple[str, int | tuple[int]], ...]

    def __post_init__(self) -> None:
        names = [n for n, _ in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"field names must be unique, got {names}")

    @staticmethod
    def _n(shape) -> int:
        return shape[0] if isinstance(shape, tuple) else shape

    def is_vector(self, name: str) -> bool:
        return isinstance(dict(self.fields)[name], tuple)

    @property
    def size(self) -> int:
        return sum(self._n(k) for _, k in self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.fields)

    def __contains__(self, name: str) -> bool:
        return name in self.names

    def offset(self, name: str) -> int:
        pos = 0
        for n, k in self.fields:
            if n == name:
                return pos
            pos += self._n(k)
        raise KeyError(f"no field {name!r} in the layout {self.names}")

    def components(self, name: str) -> int:
        return self._n(dict(self.fields)[name])

    def columns(self, name: str) -> slice:
        a = self.offset(name)
        return slice(a, a + self.components(name))

    def indices(self, names) -> list[int]:
        """Component positions of scalar fields, in the order given."""
        return [self.offset(n) for n in names]

    def take(self, arr, name: str):
        """Columns of ``name`` in a (nodes, size) array (a vector field keeps its columns)."""
        cols = self.columns(name)
        return arr[..., cols] if self.is_vector(name) else arr[..., cols.start]

    def split(self, components) -> dict:
        """Name -> UFL expression for one copy given its scalar components (sequence)."""
        import ufl

        out = {}
        for name, k in self.fields:
            a = self.offset(name)
            out[name] = (
                ufl.as_vector([components[a + i] for i in range(self._n(k))])
                if isinstance(k, tuple)
                else components[a]
            )
        return out
