"""Tiny scenes of every level (tests only): each writes every kind of output file it has
(fields, history, checkpoints, pictures, summary) in a few seconds."""

from __future__ import annotations

from hostile import STATISTICAL

CE_1D = """model = "chemo-electric"
[geometry]
dim = 1
bath = [0.015]
gel = [0.005]
symmetry = "half"
bulk_size = 2.5e-4
growth = 1.3
[time]
end = 2.0
dt_initial = 1.0e-3
dt_max = 0.5
tolerance = 1.0e-2
[output]
every = 3
checkpoint_every = 4
"""
CEM_1D = CE_1D.replace('"chemo-electric"', '"chemo-electro-mechanical"')
EN_1D = """model = "electroneutral"
[geometry]
dim = 1
bath = [0.015]
gel = [0.005]
symmetry = "half"
bulk_size = 2.5e-4
[time]
end = 2.0
dt_initial = 1.0e-3
dt_max = 0.5
tolerance = 1.0e-2
[output]
every = 3
checkpoint_every = 4
"""
PM_1D = EN_1D.replace('"electroneutral"', '"porous-media"') + "[gel]\npermeability = 1e-12\n"
DE_2D = """model = "discrete-element"
[geometry]
dim = 2
bath = [0.015, 0.015]
gel = [0.005, 0.005]
symmetry = "quarter"
interface_size = 5.0e-4
bulk_size = 5.0e-4
cells = "quad"
[time]
end = 100.0
[discrete]
chem_steps = 8
[output]
checkpoint_every = 3
"""
SCENES = {
    "statistical": STATISTICAL,
    "chemo-electric": CE_1D,
    "chemo-electro-mechanical": CEM_1D,
    "electroneutral": EN_1D,
    "porous-media": PM_1D,
    "discrete-element": DE_2D,
}
