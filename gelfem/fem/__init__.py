"""Finite element levels (dolfinx): chemo-electric space-time dG(q) and its mechanics coupling."""
