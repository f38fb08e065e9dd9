"""Issue 36 part 1: electrodes with waveforms on the Debye-resolved levels.

References written here from closed forms (no gelfem function computes them):
- Ohmic limit: a charged gel slab between a reversible electrode and the far bath, a small
  current step; before any concentration polarisation (t << L^2/D, here sqrt(D t)/L ~ 1e-3)
  and far after the charge relaxation (t >> lambda_D^2/D) the drop is i times the series
  resistance of bath and gel, kappa = F^2 sum z^2 D c / RT (gel: Donnan concentrations);
  the Debye layers add ~ lambda_D/L ~ 1e-5 of it.
- Blocking electrodes: a 1D cell of half-width L of a symmetric 1:1 salt (equal D) between
  two blocking electrodes, a small step V << RT/F. Linear theory (Debye-Hueckel) gives the
  final charge sigma = eps V / (2 lambda_D) coth(L/lambda_D) (the two Gouy-Chapman
  capacitances eps/lambda_D in series) and the charging time tau = lambda_D L / D (Bazant,
  Thornton, Ajdari, PRE 70 (2004) 021506); the exact slowest mode of the linear problem is
  tau = kappa lambda_D L / D with tanh(kappa L/lambda_D)/kappa = (L/lambda_D)(1 - kappa^2).
"""

import csv
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from conftest import summaries_serial_and_two_ranks
from gelfem import scene as scn
from gelfem.waveforms import SLABS_PER_PERIOD, Waveform
from hostile import check_scene, one_error_line

F, R, EPS0 = 96485.33212, 8.314462618, 8.8541878128e-12  # CODATA 2018
T = 293.0
SCALING = 1.085e6  # permittivity scaling: lambda_D = 10.03 um at 1 mM
NEWTON_TIGHT = {"newton_atol": 1e-14, "newton_rtol": 1e-12, "newton_stol": 1e-12, "newton_max_it": 40}


def history(path):
    rows = list(csv.reader(open(path / "history.csv")))
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {h.split(" [")[0]: data[:, k] for k, h in enumerate(rows[0])}


def run(d: dict, out):
    from gelfem.fem import driver

    return driver.run(scn.parse(d), out), history(out)


# ------------------------------------------------------------------------------ waveforms
def test_waveform_values_integrals_and_breakpoints():
    step = Waveform("step", amplitude=2.0, offset=0.5, start=1.0)
    assert [step.value(t) for t in (0.0, 1.0, 1.0 + 1e-12, 5.0)] == [0.5, 0.5, 2.5, 2.5]
    ramp = Waveform("ramp", amplitude=3.0, offset=-1.0, start=1.0, ramp_time=2.0)
    assert [ramp.value(t) for t in (0.5, 1.0, 2.0, 3.0, 9.0)] == [-1.0, -1.0, 0.5, 2.0, 2.0]
    sine = Waveform("sine", amplitude=0.1, offset=0.02, start=0.25, frequency=4.0)
    assert sine.value(0.25 + 1 / 16) == pytest.approx(0.12, abs=1e-15)  # a quarter period
    assert sine.value(0.1) == 0.02
    table = Waveform("table", table=((0.0, 1.0), (1.0, 3.0), (3.0, -1.0)))
    assert [table.value(t) for t in (0.0, 0.5, 2.0, 4.0)] == [1.0, 2.0, 1.0, -1.0]
    assert table.before() == 1.0 and sine.before() == 0.02
    for w in (step, ramp, sine, table):  # the integral against quadrature of the values
        for t0, t1 in ((0.0, 0.7), (0.3, 2.6), (1.0, 6.0)):
            ref = quad(w.value, t0, t1, points=[1.0, 2.0, 3.0], limit=200)[0]
            assert w.integral(t0, t1) == pytest.approx(ref, rel=1e-9, abs=1e-12)
    assert [(b.t, b.restart) for b in step.breakpoints()] == [(1.0, True)]
    assert [b.t for b in ramp.breakpoints()] == [1.0, 3.0]
    assert [b.t for b in table.breakpoints()] == [0.0, 1.0, 3.0]
    assert sine.longest_slab() == pytest.approx(1 / (SLABS_PER_PERIOD * 4.0))
    assert step.longest_slab() == math.inf


# ------------------------------------------------------------------------------ scenes
def blocking_cell(h=1.25e-6, end=1.0, dt_max=0.01, V=0.0025, L=1e-3, right=None):
    """A 1D bath cell [-L, L] (an uncharged 'gel' in its middle) between blocking electrodes."""
    return {
        "model": "chemo-electric",
        "geometry": {
            "dim": 1,
            "bath": [2 * L],
            "gel": [L],
            "symmetry": "none",
            "interface_size": h,
            "bulk_size": h,
        },
        "gel": {"fixed_charge": 0.0},
        "bath": {"salt_initial": 1.0, "salt": 1.0},
        "physics": {"permittivity_scaling": SCALING},
        "time": {"end": end, "dt_initial": 1e-4, "dt_max": dt_max, "scheme": "dG1"},
        "output": {"xdmf": False, "png": False},
        "electrodes": [
            {"boundary": "x-", "kind": "blocking", "amplitude": V},
            right or {"boundary": "x+", "kind": "blocking"},
        ],
    }


def ohmic_cell(i=0.1, end=2e-6, **wave):
    """A 1D gel slab (1 mm, c_A = 2 mM) in 1 mM NaCl: a reversible electrode at x = -1.5 mm,
    the far bath (psi = 0) at x = +1.5 mm."""
    return {
        "model": "chemo-electric",
        "geometry": {
            "dim": 1,
            "bath": [0.003],
            "gel": [0.001],
            "symmetry": "none",
            "growth": 1.3,
            "bulk_size": 1e-4,
        },
        "gel": {"fixed_charge": 2.0},
        "bath": {"salt_initial": 1.0, "salt": 1.0},
        "time": {"end": end, "dt_initial": 1e-9, "scheme": "dG1"},
        "numerics": dict(NEWTON_TIGHT),
        "output": {"xdmf": False, "png": False},
        "electrodes": [{"boundary": "x-", "kind": "reversible", "amplitude": i, **wave}],
    }


def series_resistance(c_s=1.0, c_A=2.0, D=1e-7, bath=0.002, gel=0.001) -> float:
    """Ohm m^2: bath (1:1 salt c_s) and gel (Donnan c+, c-) in series, kappa = F^2 sum z^2 D c/RT."""
    c_minus = (math.sqrt(c_A**2 + 4 * c_s**2) - c_A) / 2
    kappa_bath = F**2 * D * 2 * c_s / (R * T)
    kappa_gel = F**2 * D * (2 * c_minus + c_A) / (R * T)
    return bath / kappa_bath + gel / kappa_gel


def debye(c=1.0) -> tuple[float, float]:
    """(eps, lambda_D) of the scaled permittivity, 1:1 salt c (mol/m^3)."""
    eps = 80 * EPS0 * SCALING
    return eps, math.sqrt(eps * R * T / (2 * F**2 * c))


# ------------------------------------------------------------------------------ physics
def test_ohmic_limit_of_a_gel_between_reversible_electrodes(tmp_path):
    i = 0.1  # A/m^2: a drop of ~0.014 RT/F
    summary, h = run(ohmic_cell(i), tmp_path)
    e = summary["electrodes"]["electrode0"]
    drop = i * series_resistance()
    assert e["potential"] == pytest.approx(drop, rel=1e-3)  # measured 1.1e-4
    assert e["current_density"] == i and e["current"] == i  # 1D: per unit area
    assert e["charge"] == pytest.approx(i * 2e-6, rel=1e-12)
    assert h["electrode0_potential"][0] == pytest.approx(0.0, abs=1e-12)  # no current before t = 0


def test_the_deforming_level_takes_the_electrode_too(tmp_path):
    """chemo-electro-mechanical (its small slabs fail, on main too: 10 ms slabs here, where the
    gel's concentration polarisation adds 0.7 % to the Ohmic drop): the fixed domain's drop."""
    drops = {}
    for model in ("chemo-electro-mechanical", "chemo-electric"):
        d = ohmic_cell(end=1e-2)
        d["model"] = model
        d["time"]["dt_initial"] = 1e-3
        summary, _ = run(d, tmp_path / model)
        drops[model] = summary["electrodes"]["electrode0"]["potential"]
    assert drops["chemo-electro-mechanical"] == pytest.approx(drops["chemo-electric"], rel=1e-3)  # 2.6e-4
    assert drops["chemo-electric"] == pytest.approx(0.1 * series_resistance(), rel=1.5e-2)  # 7.4e-3


@pytest.fixture(scope="module")
def blocking(tmp_path_factory):
    out = tmp_path_factory.mktemp("blocking")
    return run(blocking_cell(), out)


def test_blocking_cell_charges_with_the_rc_time_of_bazant_thornton_ajdari(blocking):
    _, h = blocking
    L, D = 1e-3, 1e-7
    eps, lam = debye()
    tau = lam * L / D
    kappa = brentq(lambda k: math.tanh(k * L / lam) / k - (L / lam) * (1 - k * k), 0.5, 1.0)
    t, q = h["t"], h["electrode0_charge"]
    final = q[-1]  # t = 10 tau: within e^-10 of the end
    sel = (t > tau) & (t < 4 * tau)  # the fast modes (lambda^2/D = tau/100) have gone
    fitted = -1.0 / np.polyfit(t[sel], np.log(1 - q[sel] / final), 1)[0]
    assert fitted == pytest.approx(tau, rel=0.02)  # measured -3.4e-3
    assert fitted == pytest.approx(kappa * tau, rel=5e-3)  # the exact linear mode: 1.6e-3


def test_blocking_cell_final_charge_is_the_gouy_chapman_capacitance(blocking):
    summary, h = blocking
    L, V = 1e-3, 0.0025
    eps, lam = debye()
    sigma = eps * V / (2 * lam) / math.tanh(L / lam)  # C/m^2: eps/lambda per electrode, in series
    assert h["electrode0_charge"][-1] == pytest.approx(sigma, rel=1e-2)  # measured 2.0e-3 (h = lambda/8)


def test_blocking_cell_conserves_charge(blocking):
    summary, h = blocking
    q0, q1 = h["electrode0_charge"], h["electrode1_charge"]
    scale = np.abs(q0).max()
    # closed cell: the ions' net charge stays zero, so the two electrodes carry opposite charges
    assert abs(summary["domain_charge"]) <= 1e-12 * scale  # measured 1.4e-13
    assert np.abs(q0 + q1).max() <= 1e-12 * scale
    # the charge passed is the time integral of the current (slab means)
    dt = np.diff(h["t"])
    assert np.cumsum(h["electrode0_current"][1:] * dt) == pytest.approx(q0[1:], rel=1e-9, abs=1e-12 * scale)
    assert np.all(h["electrode0_potential"][1:] == 0.0025) and np.all(h["electrode1_potential"] == 0.0)


def test_slabs_end_at_the_waveforms_breakpoints(tmp_path):
    table = [[0.0, 0.0], [0.013, 0.001], [0.031, -0.001]]
    right = {"boundary": "x+", "kind": "blocking", "waveform": "table", "table": table}
    d = blocking_cell(h=5e-6, end=0.05, dt_max=0.05, right=right)
    d["electrodes"][0].update(start=0.02)
    _, h = run(d, tmp_path)
    t = list(h["t"])
    for point in (0.013, 0.02, 0.031):
        assert point in t  # exactly: the slab ends there
    k = t.index(0.02)
    assert h["electrode0_potential"][k] == 0.0 and h["electrode0_potential"][k + 1] == 0.0025
    assert h["dt"][k + 1] <= 1e-4 * (1 + 1e-12)  # after the step: time.dt_initial again
    v_table = np.interp(h["t"], *zip(*table))
    assert h["electrode1_potential"] == pytest.approx(v_table, rel=1e-9, abs=1e-15)  # (csv: 10 digits)


def test_a_sine_current_is_resolved_and_its_charge_is_its_integral(tmp_path):
    f, amp = 2e6, 0.05  # Hz, A/m^2: the period (5e-7 s) >> lambda^2/D = 1e-9 s
    summary, h = run(ohmic_cell(end=1e-6, waveform="sine", amplitude=amp, frequency=f), tmp_path)
    assert h["dt"].max() <= 1 / (SLABS_PER_PERIOD * f) * (1 + 1e-12)
    w = 2 * math.pi * f
    charge = [quad(lambda s: amp * math.sin(w * s), 0.0, t)[0] for t in h["t"]]
    assert h["electrode0_charge"] == pytest.approx(charge, rel=1e-9, abs=1e-20)
    # quasi-static: the potential follows i(t) R to the Ohmic limit's accuracy
    late = h["t"] > 2e-8
    ohm = amp * np.sin(w * h["t"][late]) * series_resistance()
    assert np.abs(h["electrode0_potential"][late] - ohm).max() <= 2e-3 * amp * series_resistance()


# ------------------------------------------------------------------------------ parallel
@pytest.mark.mpi
@pytest.mark.parametrize("case", ["ohmic", "blocking"])
def test_electrodes_serial_equals_two_ranks(tmp_path, case):
    d = ohmic_cell(end=5e-7) if case == "ohmic" else blocking_cell(h=5e-6, end=0.1)
    ser, par = summaries_serial_and_two_ranks(tmp_path, d)
    assert ser["steps"] == par["steps"]
    h_ser, h_par = history(tmp_path / "ser"), history(tmp_path / "par")
    for col, v in h_ser.items():
        if col.startswith("electrode"):
            assert h_par[col] == pytest.approx(v, rel=1e-7, abs=1e-14 + 1e-7 * np.abs(v).max()), col
    for name, e in ser["electrodes"].items():
        for key in ("current_density", "current", "potential", "charge"):
            assert par["electrodes"][name][key] == pytest.approx(e[key], rel=1e-7, abs=1e-14)


# ------------------------------------------------------------------------------ bad input
BAD = [
    ({"boundary": "w-", "kind": "blocking"}, {}, "electrodes[0].boundary: 'w-' is not an outer face"),
    ({"boundary": "x-", "kind": "faradaic"}, {}, "electrodes[0].kind: 'faradaic' is not known"),
    ({"boundary": "x-", "kind": "blocking", "waveform": "sine"}, {}, "electrodes[0].frequency: required"),
    ({"boundary": "x-", "kind": "blocking", "amplitud": 1.0}, {}, "electrodes[0].amplitud: unknown key"),
    (
        {"boundary": "x-", "kind": "blocking", "waveform": "table", "table": [[0.0, 1.0]]},
        {},
        "electrodes[0].table: needs at least 2 points",
    ),
    (
        {"boundary": "x-", "kind": "blocking"},
        {"model": "electroneutral"},
        "bath.transport: 'stirred' cannot take electrodes",
    ),
    ({"boundary": "x-", "kind": "blocking"}, {"model": "statistical"}, "electrodes: model = 'statistical'"),
    (
        {"boundary": "x-", "kind": "blocking"},
        {"geometry": {"dim": 1, "bath": [0.003], "gel": [0.001], "symmetry": "half"}},
        "electrodes[0].boundary: 'x-' is a symmetry plane",
    ),
]


@pytest.mark.parametrize("electrode, over, message", BAD)
def test_bad_electrodes_exit_2_naming_the_key(tmp_path, electrode, over, message):

    d = {
        "model": "chemo-electric",
        "geometry": {"dim": 1, "bath": [0.003], "gel": [0.001], "symmetry": "none"},
        "electrodes": [electrode],
    }
    d.update(over)
    rc, err = check_scene(tmp_path / "s.toml", d)
    assert rc == 2 and message in one_error_line(err), err


def test_reversible_electrodes_everywhere_leave_no_potential_reference():
    d = ohmic_cell()
    d["electrodes"].append({"boundary": "x+", "kind": "reversible", "amplitude": -0.1})
    with pytest.raises(scn.SceneError, match="^electrodes: every outer face is a reversible electrode"):
        scn.parse(d)


def test_a_scene_without_electrodes_has_none():
    s = scn.parse({"model": "chemo-electric"})
    assert s.electrodes == ()
