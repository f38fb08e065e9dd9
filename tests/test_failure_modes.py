"""Where methods fail, and that the failure is detected and reported, not silent."""

import numpy as np
import pytest

from test_chemo_electric import equilibrium, node_values, scene_1d
from gelfem.theory import donnan_state


def _disturbed(**over):
    from gelfem.fem import problem as ce

    p = equilibrium(scene_1d(**over), 2.0)
    ce.set_bath(p, 1.0)
    ce.exchange_bath(p, 2.0, 1.0)  # the double layer is out of balance: charge must relax
    return p


@pytest.mark.parametrize("variable", ["log", "concentration"])
@pytest.mark.parametrize("factor,diverges", [(0.5, False), (1e3, True)])
def test_staggered_diverges_above_charge_relaxation_time(factor, diverges, variable):
    """Measured: stable up to ~2 tau, diverging from ~10 tau (log: overflow and a failed
    solve within 2 steps at 1e3 tau; concentration: space charge oscillating 40-400x)."""
    from gelfem.fem.stepping.march import march
    from gelfem.fem.stepping.staggered import charge_relaxation_time, max_space_charge, staggered_run

    p = _disturbed(numerics={"variable": variable})
    tau = charge_relaxation_time(p)
    rho0 = max_space_charge(p)
    hist = list(staggered_run(p, factor * tau, 12))
    rho = np.array([h[1] for h in hist])  # NaN once it has overflowed
    blew_up = (not hist[-1][2]) or not np.all(np.isfinite(rho)) or rho.max() > 20 * rho0
    assert blew_up == diverges, hist
    # the monolithic slab converges at the same step
    q = _disturbed(numerics={"variable": variable})
    results = list(march(q, 12 * factor * tau, factor * tau, factor * tau, 1.0, 12, fixed_dt=True))
    assert len(results) == 12 and np.isfinite(max_space_charge(q))
    assert max_space_charge(q) < 10 * rho0


def test_coarse_mesh_concentration_variable_wrong_log_exact():
    """A 2D mesh ~1e4 Debye lengths coarse at the interface: the concentration variable misses
    the Donnan plateau (measured 1.4e-4 relative), the log variable is exact at equilibrium
    (the Boltzmann factors are nodal), and both runs are warned about."""
    from gelfem.fem.driver import resolution_warning

    coarse = {
        "dim": 2,
        "bath": [0.015, 0.015],
        "gel": [0.005, 0.005],
        "symmetry": "quarter",
        "interface_size": 1e-4,
        "bulk_size": 2.5e-4,
    }
    ref = donnan_state((1, -1), (2.0, 2.0), 2.0)
    errs = {}
    for var in ("log", "concentration"):
        p = equilibrium(scene_1d(geometry=coarse, numerics={"variable": var}), 2.0)
        assert p.smesh.h_min_over_debye > 1e4
        c, _ = node_values(p, [0.0, 0.0])
        errs[var] = max(abs(c[k] - ref.c_gel[k]) / ref.c_gel[k] for k in range(2))
        warn = resolution_warning(p.smesh, p.scene)
        assert warn is not None and "does not resolve the Debye layer" in warn
    assert errs["log"] < 1e-9
    assert errs["concentration"] > 5e-5


def test_consistent_mass_gets_the_interface_jump_wrong():
    """Without lumping the charge term, the gel node next to the interface is off by ~5%;
    lumping (the default) makes the nodal Donnan balance exact."""
    coarse = {"interface_size": 1e-4, "bulk_size": 2.5e-4}
    exact = donnan_state((1, -1), (2.0, 2.0), 2.0).c_gel[1]
    lumped = _interface_jump(scene_1d(geometry=coarse))
    consistent = _interface_jump(scene_1d(geometry=coarse, numerics={"lumped": False}))
    assert lumped == pytest.approx(exact, rel=1e-8)
    assert abs(consistent - exact) > 0.02 * exact  # measured 5%


def _interface_jump(scene):
    """Cl- on the last gel node before the interface of a coarse mesh."""
    p = equilibrium(scene, 2.0)
    x = p.W1.tabulate_dof_coordinates()[:, 0]
    arr = p.w1.x.array.reshape(-1, 3)
    c = np.exp(arr[:, 1]) if p.data.variable == "log" else arr[:, 1]
    c = c * p.scales.concentration
    gel = x < 0.0025 - 1e-12
    return c[gel][np.argmax(x[gel])]


def test_run_that_cannot_go_on_stops_cleanly(tmp_path):
    """Newton cannot converge (1 iteration allowed): exit status 3, one clear line,
    history.csv and the XDMF written so far stay readable."""
    from conftest import ROOT, run_cli

    text = (ROOT / "demos" / "fixed_domain_1d.toml").read_text()
    text += "\n[numerics]\nnewton_max_it = 1\n"
    f = tmp_path / "s.toml"
    f.write_text(text.replace("dt_initial = 1.0e-3", "dt_initial = 1.0"))
    out = tmp_path / "out"
    p = run_cli(["run", f, "--out", out])
    assert p.returncode == 3, p.stderr[-2000:]
    assert "run stopped" in p.stderr and "Traceback" not in p.stderr
    rows = (out / "history.csv").read_text().splitlines()
    assert rows[0].startswith("t [s]") and len(rows) >= 2
    import h5py

    with h5py.File(out / "fields.h5", "r") as h5:
        assert len(h5.keys()) > 0
