"""Gmsh builders for the gel-in-bath box (named physical groups) and meshio readers."""

from .box import MeshSpec, axis_intervals, build_gel_in_bath, mesh_spec  # noqa: F401
