"""Issue 36: reversible electrodes on the stagnant-bath electroneutral rung (the bath on the
mesh without its double layer, ``fem.blocks.bath_electrodes``).

References written here from closed forms (no gelfem function computes them):
- Ohmic limit: the cell of tests/test_electrodes.py (a charged gel slab between a reversible
  electrode and the far bath), a small current, before any concentration polarisation: the
  drop is i times the series resistance of bath and gel, kappa = F^2 sum z^2 D c / RT (gel:
  Donnan concentrations). Without a double layer there is no charging transient at all.
- The charge passed is the time integral of the programme's current, here a sine (its
  integral in closed form).
- The Debye-resolved chemo-electric level on the same cell: the two differ by the double
  layers the rung leaves out (lambda_D / L ~ 1e-5 here) and by their meshes.
"""

import math

import numpy as np
import pytest

from conftest import summaries_serial_and_two_ranks
from test_electrodes import history, ohmic_cell, run, series_resistance

# constant current 1 A/m^2 after 1 ns; the table's points are breakpoints, so that both
# levels' histories have rows at these times
BULK = 1e-5  # m: cells that resolve the early diffusion layer at the electrode
PLATEAU = [[0.0, 0.0], [1e-9, 1.0], [1e-5, 1.0], [1e-4, 1.0], [1e-3, 1.0], [1e-2, 1.0], [0.1, 1.0]]


def rung(i=0.1, end=2e-6, model="electroneutral", **wave) -> dict:
    d = ohmic_cell(i, end=end, **wave)
    d["model"] = model
    d["bath"]["transport"] = "diffusion"
    # the potential follows from the ions' rows, whose fluxes a slab scales by its length:
    # slabs of 1e-9 s leave it ~1e-6 V loose at newton_atol = 1e-14 (2.6e-3 of this drop)
    d["time"]["dt_initial"] = 1e-7
    return d


def test_ohmic_limit_on_the_stagnant_rung(tmp_path):
    i = 0.1  # A/m^2: a drop of ~0.014 RT/F
    summary, h = run(rung(i), tmp_path)
    e = summary["electrodes"]["electrode0"]
    drop = i * series_resistance()
    assert e["potential"] == pytest.approx(drop, rel=5e-5)  # measured 7.4e-6
    assert e["kind"] == "reversible" and e["current_density"] == i and e["current"] == i
    late = h["t"] > 0
    assert np.abs(h["electrode0_potential"][late] / drop - 1).max() < 5e-5  # measured 7.4e-6


def test_a_sine_current_on_the_rung_passes_its_integral_ohmically(tmp_path):
    f, amp = 2e6, 0.05  # Hz, A/m^2: sqrt(D t)/L ~ 3e-4 at the end
    _, h = run(rung(end=1e-6, waveform="sine", amplitude=amp, frequency=f), tmp_path)
    w = 2 * math.pi * f
    charge = amp * (1 - np.cos(w * h["t"])) / w
    assert h["electrode0_charge"] == pytest.approx(charge, rel=1e-9, abs=1e-20)
    late = h["t"] > 2e-8  # after the first slabs, as on the chemo-electric level
    ohm = amp * np.sin(w * h["t"][late]) * series_resistance()
    err = np.abs(h["electrode0_potential"][late] - ohm).max() / (amp * series_resistance())
    assert err <= 5e-4  # measured 5.1e-5


def test_the_rung_follows_the_chemo_electric_potential_history(tmp_path):
    runs = {}
    for model in ("electroneutral", "chemo-electric"):
        out = tmp_path / model
        out.mkdir()
        d = rung(end=0.1, model=model, waveform="table", table=PLATEAU)
        d["geometry"]["bulk_size"] = BULK
        _, h = run(d, out)
        at = [int(np.argmin(np.abs(h["t"] - t))) for t, _ in PLATEAU[2:]]
        assert np.allclose(h["t"][at], [t for t, _ in PLATEAU[2:]], rtol=1e-12)
        runs[model] = h["electrode0_potential"][at]
    rung_psi, ce = runs["electroneutral"], runs["chemo-electric"]
    assert ce[-1] > 1.02 * ce[0]  # the concentration polarisation grows the drop by 2.4 %
    # measured 2.7e-5 (at 1e-5 s; 3.2e-6 at 0.1 s): O(lambda_D / L) = 1e-5 (with 1e-4 m
    # cells, 4.4e-4: the meshes' errors in the diffusion layer at the electrode)
    assert np.abs(rung_psi / ce - 1).max() < 2e-4


def square(model: str) -> dict:
    """A 2D gel quarter in its bath at rest, a reversible electrode on the bath's face x+, the
    far bath on y+."""
    return {
        "model": model,
        "geometry": {"dim": 2, "gel": [0.002, 0.002], "bath": [0.006, 0.006], "symmetry": "quarter"}
        | {"bulk_size": 1e-3},
        "gel": {"fixed_charge": 2.0, "shear_modulus": 1e4, "permeability": 1e-14},
        "bath": {"salt_initial": 1.0, "salt": 1.0, "transport": "diffusion"},
        "time": {"end": 3e-5, "dt_initial": 1e-6, "scheme": "dG1"},
        "output": {"xdmf": False, "png": False},
        "electrodes": [{"boundary": "x+", "kind": "reversible", "amplitude": 0.1}],
    }


def test_the_porous_media_rung_takes_the_electrode_too(tmp_path):
    """Before the gel moves (3e-5 s << its poroelastic time) the deforming rung's electrode
    potential is the fixed-domain rung's on the same mesh; the current is i times the face
    (3 mm of the quarter)."""
    runs = {}
    for model in ("electroneutral", "porous-media"):
        (tmp_path / model).mkdir()
        runs[model], _ = run(square(model), tmp_path / model)
    fixed, moving = (runs[m]["electrodes"]["electrode0"] for m in ("electroneutral", "porous-media"))
    assert moving["current"] == pytest.approx(0.1 * 0.003, rel=1e-12)
    assert moving["potential"] > 0
    assert moving["potential"] == pytest.approx(fixed["potential"], rel=3e-5)  # measured 3.6e-6


@pytest.mark.mpi
def test_the_rung_serial_equals_two_ranks(tmp_path):
    ser, par = summaries_serial_and_two_ranks(tmp_path, rung(end=5e-7))
    assert ser["steps"] == par["steps"]
    h_ser, h_par = history(tmp_path / "ser"), history(tmp_path / "par")
    # measured 8.9e-7 (the potential's looseness at newton_atol, see rung)
    for col, v in h_ser.items():
        if col.startswith("electrode"):
            assert h_par[col] == pytest.approx(v, rel=5e-6, abs=1e-14 + 5e-6 * np.abs(v).max()), col
    assert par["electrodes"]["electrode0"]["potential"] == pytest.approx(
        ser["electrodes"]["electrode0"]["potential"], rel=5e-6
    )


BAD = [
    (
        {"kind": "blocking"},
        {"bath": {"transport": "diffusion"}},
        'electrodes[0].kind: "blocking" needs the double layer',
    ),
    (
        {"kind": "reversible"},
        {},
        "bath.transport: 'stirred' cannot take electrodes on model = 'electroneutral'",
    ),
    (
        {"kind": "reversible"},
        {"bath": {"transport": "stirred"}, "model": "porous-media"},
        "bath.transport: 'stirred' cannot take electrodes on model = 'porous-media'",
    ),
]


@pytest.mark.parametrize("electrode, over, message", BAD)
def test_bad_electrodes_on_the_rung_exit_2_naming_the_key(tmp_path, electrode, over, message):
    from hostile import check_scene, one_error_line

    d = {
        "model": "electroneutral",
        "geometry": {"dim": 1, "bath": [0.003], "gel": [0.001], "symmetry": "none"},
        "electrodes": [{"boundary": "x-", **electrode}],
    }
    d.update(over)
    rc, err = check_scene(tmp_path / "s.toml", d)
    assert rc == 2 and message in one_error_line(err), err
