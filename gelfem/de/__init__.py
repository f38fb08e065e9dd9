"""Discrete element model (numpy/scipy only, never dolfinx): particles at the gel's mesh
vertices, Euler-Bernoulli beams along its edges, ion diffusion on the particle graph."""
