"""The documented demos (demos/demo_*.py) run as a user runs them, and their results are the
physics they claim. Each script runs in serial in a fresh interpreter; the finite-element
ones also under ``mpirun -n 2``, which must give the serial numbers. References are written
here: the Donnan state of a 1:1 salt in closed form, its Poisson-Boltzmann interface
potential, the Debye length, and the hand-written swelling balance of
``swelling_reference``.

The scripts run shortened (``CI=true``: 1D cuts and coarser lattices, a few minutes in all);
``GELFEM_DEMOS_FULL=1`` runs them as written (the full 2D scenes, ~15 min)."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import closed_forms as cf
import swelling_reference as ref
from conftest import PYTHON, ROOT, run_mpi

DEMOS = ROOT / "demos"
FULL = bool(os.environ.get("GELFEM_DEMOS_FULL"))
RT_F = 8.314462618 * 293.0 / 96485.33212  # V
C_A0, SALT0, SALT = 2.0, 2.0, 1.0  # mM: the paper's gel and baths
FE = (
    "swelling",
    "fixed_domain",
    "electroneutral",
    "porous_media",
    "swelling_darcy",
    "auto",
    "bead",
    "strip",
    "bending",
    "bode",
)
SCRIPTS = FE + ("statistical", "discrete_elements")
# the Bode demo's strip is demo_bending's on its solver path (a sine for a table: the waveform
# is evaluated alike on every rank), whose two ranks are run: the Bode demo runs serial only
PARALLEL = tuple(name for name in FE if name != "bode")


def donnan_1to1(c_fixed: float, salt: float) -> tuple[float, float]:
    """(c+, c-) in a gel of bound anions c_fixed against a 1:1 bath: c+ c- = salt^2,
    c+ = c- + c_fixed."""
    c_minus = (math.sqrt(c_fixed**2 + 4 * salt**2) - c_fixed) / 2
    return c_minus + c_fixed, c_minus


def donnan_potential(c_fixed: float, salt: float) -> float:
    return -RT_F * math.asinh(c_fixed / (2 * salt))


def interface_potential(c_fixed: float, salt: float) -> float:
    """Poisson-Boltzmann first integral across the double layer of a 1:1 salt: the field
    (dy/dx)^2 from the bath side, 2 K (cosh y - 1), equals the gel side's,
    2 K (cosh y - cosh y_D) + 2 K b (y - y_D) (b = c_fixed / (2 salt)), at the interface."""
    b = c_fixed / (2 * salt)
    y_d = -math.asinh(b)
    return RT_F * (y_d + (math.cosh(y_d) - 1) / b)


def _env() -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    if FULL:
        env.pop("CI", None)
    else:
        env["CI"] = "true"
    return env


def run_script(name: str, cwd: Path, mpi: bool = False, monkeypatch=None) -> str:
    """Run demos/demo_<name>.py with ``cwd`` as its working directory (it writes out/...);
    return its standard output."""
    script = DEMOS / f"demo_{name}.py"
    cwd.mkdir(parents=True, exist_ok=True)
    if mpi:  # conftest.run_mpi passes this process's environment on
        env = _env()
        for k in ("CI", "MPLBACKEND"):
            if k in env:
                monkeypatch.setenv(k, env[k])
            else:
                monkeypatch.delenv(k, raising=False)
        return run_mpi([script], cwd=cwd, timeout=1800).stdout
    p = subprocess.run(
        [PYTHON, str(script)], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=1800
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return p.stdout


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """{script name: its working directory after a serial run} (each run once)."""
    done: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in done:
            cwd = tmp_path_factory.mktemp(f"demo_{name}")
            run_script(name, cwd)
            done[name] = cwd
        return done[name]

    return get


def _summary(path: Path) -> dict:
    return json.loads(path.read_text())


def _history(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def _figure(path: Path) -> None:
    assert path.stat().st_size > 10000, path


# --- what each demo shows -------------------------------------------------------------------


def check_swelling(cwd: Path) -> None:
    out = cwd / "out" / "demo_swelling"
    with open(out / "compare.csv", newline="") as fh:
        rows = {r["level"]: r for r in csv.DictReader(fh)}
    dim = 2 if FULL else 1
    Q, _ = ref.swelling("NaCl", SALT0, SALT, C_A0, dim=dim)
    na, cl = donnan_1to1(C_A0, SALT)
    for level in ("electroneutral", "chemo-electric"):  # fixed domain: the diluted bath's Donnan state
        r = rows[level]
        assert float(r["gel_center_Na"]) == pytest.approx(na, rel=1e-6), level
        assert float(r["gel_center_Cl"]) == pytest.approx(cl, rel=1e-6), level
        assert float(r["fixed_charge"]) == pytest.approx(C_A0, rel=1e-12), level
    deforming = ["statistical", "porous-media", "chemo-electro-mechanical"]
    deforming += ["discrete-element"] if FULL else []
    for level in deforming:  # the charge diluted to c_A0 / Q, the ions at its Donnan state
        r = rows[level]
        q = float(r["swelling_ratio"])
        assert q == pytest.approx(Q, rel=2e-6), level
        assert float(r["fixed_charge"]) == pytest.approx(C_A0 / Q, rel=2e-6), level
        na_q, cl_q = donnan_1to1(C_A0 / Q, SALT)
        assert float(r["gel_center_Na"]) == pytest.approx(na_q, rel=2e-6), level
        assert float(r["gel_center_Cl"]) == pytest.approx(cl_q, rel=5e-6), level
    if not FULL:
        assert rows["discrete-element"]["status"] == "skipped" and "dim" in rows["discrete-element"]["reason"]
    _figure(out / "figure7.png")
    _figure(out / "swelling.png")


def check_fixed_domain(cwd: Path) -> None:
    out = cwd / "out" / "demo_fixed_domain"
    s = _summary(out / "summary.json")
    na, cl = donnan_1to1(C_A0, SALT)
    assert s["gel_center"]["Na"] == pytest.approx(na, abs=2e-6)
    assert s["gel_center"]["Cl"] == pytest.approx(cl, abs=2e-6)
    assert s["donnan_potential"] == pytest.approx(donnan_potential(C_A0, SALT), rel=1e-5)
    assert s["interface_potential"] == pytest.approx(interface_potential(C_A0, SALT), rel=1e-3)  # 1.5e-4
    assert s["mesh"]["h_min_over_debye"] <= 0.26
    _figure(out / "debye_layer.png")


def check_electroneutral(cwd: Path) -> None:
    out = cwd / "out" / "demo_electroneutral"
    s = _summary(out / "summary.json")
    na, cl = donnan_1to1(C_A0, SALT)
    assert s["gel_center"]["Na"] == pytest.approx(na, rel=1e-7)
    assert s["gel_center"]["Cl"] == pytest.approx(cl, rel=1e-7)
    assert s["gel_mean"]["Na"] == pytest.approx(na, rel=1e-5)
    h = _history(out / "history.csv")  # electroneutral at the centre at every time
    for c_na, c_cl in zip(h["gel_centre_Na [mol/m^3]"], h["gel_centre_Cl [mol/m^3]"]):
        assert c_na - c_cl == pytest.approx(C_A0, rel=1e-8)
    _figure(out / "electroneutral_history.png")


def check_porous_media(cwd: Path) -> None:
    out = cwd / "out" / "demo_porous_media"
    s = _summary(out / "summary.json")
    Q, _ = ref.swelling("NaCl", SALT0, SALT, C_A0, dim=2)
    assert s["swelling_ratio"] == pytest.approx(Q, rel=1e-6)
    na, _ = donnan_1to1(C_A0 / Q, SALT)
    assert s["gel_center"]["Na"] == pytest.approx(na, rel=1e-6)
    v = _history(out / "history.csv")["swelling_ratio"]
    # swells at the solvent's pace, monotone and without overshoot, to 5e-5 of the swelling
    # (measured on 0.5.2: a late dip of 1.5e-5 and an overshoot of 1.4e-5 of Q - 1, within the
    # slab control's tolerance: 1e-6 in V/V0 on the last, 40000 s slabs)
    assert all(b >= a - 5e-5 * (Q - 1) for a, b in zip(v, v[1:]))
    assert min(v) >= 1 - 1e-9 and max(v) <= Q + 5e-5 * (Q - 1)
    _figure(out / "porous_media_swelling.png")


def check_swelling_darcy(cwd: Path) -> None:
    out = cwd / "out" / "demo_swelling_darcy"
    Q, _ = ref.swelling("NaCl", SALT0, SALT, C_A0, dim=2 if FULL else 1)
    runs = {k: _summary(out / k / "summary.json") for k in ("instant", "darcy")}
    for k, s in runs.items():
        assert s["swelling_ratio"] == pytest.approx(Q, rel=1e-5), k
        assert s["fixed_charge_change"] < 1e-10, k  # the bound charge is conserved
        assert s["gel_center_fixed_charge"] == pytest.approx(C_A0 / Q, rel=1e-5), k
    assert runs["darcy"]["swelling_monotone"] is True
    # no overshoot beyond the slab control's tolerance (measured 3.2e-5 of the swelling, 1D)
    assert runs["darcy"]["swelling_ratio_max"] <= Q + 1e-4 * (Q - 1)
    assert runs["instant"]["swelling_ratio_max"] > 1 + 2 * (Q - 1)  # the trapped ions' jump
    _figure(out / "swelling_darcy.png")


def check_auto(cwd: Path) -> None:
    out = cwd / "out" / "demo_auto"
    chosen = {
        "equilibrium": "statistical",
        "kinetics": "porous-media",
        "kinetics_tolerance_0.1": "electroneutral",
        "double_layer_1d": "chemo-electro-mechanical",
    }
    eps = 80 * 8.8541878128e-12
    for name, level in chosen.items():
        s = _summary(out / name / "summary.json")
        assert s["model"] == s["model_choice"]["chosen"] == level, name
        # the Debye length of the gel in its initial bath, closed form: the ionic strength
        # of the 2 mM Donnan state, c+ + c-
        ionic = sum(donnan_1to1(C_A0, SALT0))
        debye = math.sqrt(eps * 8.314462618 * 293.0 / (96485.33212**2 * ionic))
        dim = 1 if name.endswith("1d") else 2
        assert s["model_choice"]["estimates"]["electroneutrality"] == pytest.approx(
            2 * debye * dim / 0.005, rel=1e-6
        ), name
        Q, _ = ref.swelling("NaCl", SALT0, SALT, C_A0, dim=dim)
        rigid = s["model_choice"]["estimates"]["rigid_gel"]
        if name.startswith("kinetics"):  # asked at 10 s and 100 s: the swelling got part way
            assert s["model_choice"]["times"] == [10.0, 100.0]
            assert 0 < rigid < Q - 1, name
            assert s["model_choice"]["settings"]["bath.transport"]["value"] == "diffusion"
        else:  # an equilibrium question: all of it
            assert rigid == pytest.approx(Q - 1, rel=1e-8), name
    assert _summary(out / "equilibrium" / "summary.json")["swelling_ratio"] == pytest.approx(
        ref.swelling("NaCl", SALT0, SALT, C_A0, dim=2)[0], rel=1e-10
    )
    _figure(out / "auto_choice.png")


def check_statistical(cwd: Path) -> None:
    out = cwd / "out" / "demo_statistical"
    with open(out / "salt_curves.csv", newline="") as fh:
        rows = [{k: (v if k == "salt" else float(v)) for k, v in r.items()} for r in csv.DictReader(fh)]
    for salt in ("NaCl", "CaCl2"):
        sel = [r for r in rows if r["salt"] == salt]
        assert len(sel) == 31
        qs = [r["Q"] for r in sel]
        assert all(b < a for a, b in zip(qs, qs[1:])), salt  # more salt, less swelling
        for r in sel:
            assert r["c_A [mM]"] == pytest.approx(C_A0 / r["Q"], rel=1e-12)  # 3D: c_A0 / Q
            (cat, an), _ = ref.donnan(salt, r["c_s [mM]"], r["c_A [mM]"])
            assert r["cation [mM]"] == pytest.approx(cat, rel=1e-9)
            assert r["anion [mM]"] == pytest.approx(an, rel=1e-9)
        one = next(r for r in sel if abs(r["c_s [mM]"] - 1.0) < 1e-9)
        assert one["Q"] == pytest.approx(ref.swelling(salt, SALT0, SALT, C_A0, dim=3)[0], rel=1e-9), salt
    for r in rows:
        if r["salt"] == "NaCl":
            assert r["psi_D [V]"] == pytest.approx(donnan_potential(r["c_A [mM]"], r["c_s [mM]"]), rel=1e-8)
            na, cl = donnan_1to1(r["c_A [mM]"], r["c_s [mM]"])
            pi = 8.314462618 * 293.0 * (na + cl - 2 * r["c_s [mM]"])
            assert r["pi [Pa]"] == pytest.approx(pi, rel=1e-8)
    _figure(out / "salt_curves.png")


def check_discrete_elements(cwd: Path) -> None:
    out = cwd / "out" / "demo_discrete_elements"
    for name, dim, particles in (("fiber", 2, 26**2), ("cube_de", 3, 11**3 if FULL else 6**3)):
        s = _summary(out / name / "summary.json")
        Q, _ = ref.swelling("NaCl", SALT0, SALT, C_A0, dim=dim)
        assert s["swelling_ratio"] == pytest.approx(Q, rel=2e-5), name  # measured 5.7e-7, 8.9e-7
        assert s["mesh"]["particles"] == particles
        assert abs(s["fixed_charge_moles_change"]) < 1e-12, name
        na, _ = donnan_1to1(C_A0 / Q, SALT)
        assert s["gel_center"]["Na"] == pytest.approx(na, rel=1e-4), name
    _figure(out / "de_swelling.png")


def _gif_frames(gif: Path, pvd: Path) -> None:
    """The animation has a frame per time step of fields.pvd (read here), frames differ."""
    import xml.etree.ElementTree as ET

    from PIL import Image

    im = Image.open(gif)
    assert im.n_frames == len(list(ET.parse(pvd).getroot().iter("DataSet"))) >= 3
    first = np.asarray(im.convert("RGB"), float)
    im.seek(im.n_frames - 1)
    assert np.abs(np.asarray(im.convert("RGB"), float) - first).max() > 0


def check_bead(cwd: Path) -> None:
    """The bead's final V/V0 against the stress balance (closed_forms), its history against
    Tanaka-Fillmore's series with the shear modulus (closed_forms), over t/tau = 0.01..3."""
    from scipy.optimize import brentq

    out = cwd / "out" / "demo_bead"
    s = _summary(out / "summary.json")
    pi0 = cf.donnan_1to1(C_A0, SALT0)["pressure"]
    pe = 1151.3383  # the scene's eigen_pressure, 1.001 pi0
    assert pe == pytest.approx(1.001 * pi0, rel=1e-7)
    l0 = cf.prestretch(pi0)
    mat = (1.0e4, 0.5, 0.02, 1.8e-5, 293.0, cf.NETWORK_K["neo-hookean"])
    lam = brentq(lambda x: cf.stress(l0 * x, l0**3 * x**3, *mat) - pe, 0.99, 1.01, xtol=1e-16)
    assert s["swelling_ratio"] == pytest.approx(lam**3, rel=1e-7)  # measured 4.5e-9 (a/4)
    M, G = cf.moduli(l0)
    a, D = 0.0025, 1e-14 * M
    tau = a**2 / (math.pi**2 * D)
    h = _history(out / "history.csv")
    t, v = np.array(h["t [s]"]), np.array(h["swelling_ratio"])
    remaining = 1 - (v - 1) / (lam**3 - 1)
    window = (t / tau >= 0.01) & (t / tau <= 3)
    assert window.sum() >= 20
    err = np.abs(remaining - cf.tanaka_fillmore_remaining(D * t / a**2, G / M))[window].max()
    print(f"bead: Tanaka-Fillmore over t/tau = 0.01..3 to {err:.4f} of the change")
    assert err < (0.01 if FULL else 0.03)  # measured 0.0086 (a/4), 0.022 (a/2.5)
    _gif_frames(out / "bead.gif", out / "fields.pvd")
    _figure(out / "bead_kinetics.png")
    _figure(out / "bead_panels.png")


def check_strip(cwd: Path) -> None:
    """The strip held at one end: its free end as thick as the free strip's lambda T, with
    lambda^2 the plane-strain Q of the hand-written balance; the clamped end does not move."""
    out = cwd / "out" / "demo_strip"
    r = _summary(out / "strip_result.json")
    Q, _ = ref.swelling("NaCl", SALT0, SALT, C_A0, dim=2)
    lam, T, L = math.sqrt(Q), 0.001, 0.01
    assert lam > 1.03
    assert r["free_end_thickness"] - T == pytest.approx((lam - 1) * T, rel=1e-5)  # 5e-6 (CI), 6e-7
    assert r["clamped_end_displacement"] < 1e-15
    assert 0.9 * (lam - 1) * L < r["free_end_axial_displacement"] < 1.1 * (lam - 1) * L
    assert 1 < _summary(out / "summary.json")["swelling_ratio"] < Q  # held at the clamp
    _gif_frames(out / "strip.gif", out / "fields.pvd")
    _figure(out / "strip_panels.png")


def check_bending(cwd: Path) -> None:
    """The strip between electrodes: it curves towards y- while the current flows, as the
    linear theory of its faces' salt (the hand-written balance of tests/test_bending.py)
    says, and relaxes towards straight after the current stops."""
    import test_bending as tb
    from gelfem.view import read_xdmf

    out = cwd / "out" / "demo_bending"
    r = _summary(out / "bending_result.json")
    assert r["curvature_on"] < 0 and r["tip_deflection_on"] < 0
    on, first = read_xdmf(out / "fields.xdmf", r["t_on"]), read_xdmf(out / "fields.xdmf", 0.0)
    _, kappa = tb.linear_theory(on, first, tb.prestretch())  # through the thickness
    print(
        f"bending: curvature {r['curvature_on']:.5f}, 2 w/L^2 {r['mean_curvature_on']:.5f}, "
        f"linear theory {kappa:.5f} 1/m"
    )
    assert r["mean_curvature_on"] == pytest.approx(kappa, rel=0.05)  # measured 2.3 % (CI)
    assert r["curvature_on"] == pytest.approx(kappa, rel=0.1)  # 7.0 %
    assert abs(r["tip_deflection_end"]) < 0.1 * abs(r["tip_deflection_on"])  # relaxed
    _gif_frames(out / "bending.gif", out / "fields.pvd")
    _figure(out / "bending_deflection.png")
    _figure(out / "bending_panels.png")


def response_from_step(t: np.ndarray, s: np.ndarray, f: float) -> complex:
    """The frequency response of a linear system from its step response s(t) (s(0) = 0,
    steady at the last time): the Fourier transform of s', by parts
    G = s_inf + i w int_0^T (s - s_inf) exp(-i w t) dt, with s linear between its samples
    (each piece integrated exactly)."""
    from scipy.integrate import quad

    w, ds = 2 * math.pi * f, s - s[-1]
    total = 0.0j
    for k in range(len(t) - 1):
        a, b, ya, yb = t[k], t[k + 1], ds[k], ds[k + 1]

        def lin(x, a=a, b=b, ya=ya, yb=yb):
            return ya + (yb - ya) * (x - a) / (b - a)

        re = quad(lambda x: lin(x) * math.cos(w * x), a, b)[0]
        im = quad(lambda x: -lin(x) * math.sin(w * x), a, b)[0]
        total += complex(re, im)
    return s[-1] + 1j * w * total


def check_bode(cwd: Path) -> None:
    """The strip under a sine current: after the transient its tip deflection is the linear
    response that the step response of the same current predicts (the transform written
    here), at each frequency in amplitude and phase. At low frequency it is the quasi-static
    (step) deflection, its phase lag w tau, tau = int (1 - s/s_inf) dt the step's mean
    response time (G = s_inf (1 - i w tau) + O(w^2) for any linear system). At high frequency
    it is diffusion-limited, Warburg-like (slope near -1/2, phase near -45 deg), not the
    first-order system of the same tau (slope -1, phase -atan(w tau) -> -90 deg)."""
    from scipy.integrate import trapezoid

    out = cwd / "out" / "demo_bode"
    r = _summary(out / "bode_result.json")
    h = _history(out / "step" / "history.csv")
    t = np.array(h["t [s]"])
    s = (np.array(h["tip_deflection [m]"]) - h["tip_deflection [m]"][0]) / 0.1  # per A/m^2
    s_inf = s[-1]
    assert s_inf < 0 and r["s_inf"] == pytest.approx(s_inf, rel=1e-12)  # towards y-
    tau = trapezoid(1 - s / s_inf, t)  # the mean response time of the step
    for f, amp, ph in zip(r["frequency"], r["amplitude"], r["phase_deg"]):
        g = response_from_step(t, s, f)
        g_phase = math.degrees(np.angle(g / s_inf))
        print(f"bode: {f:g} Hz |G| {amp:.5e} ({abs(g):.5e}), phase {ph:.3f} ({g_phase:.3f}) deg")
        # measured (CI): 3e-4, 0.02 deg to 3 Hz; 1.2e-3, 0.47 deg at 30 Hz (the step's slabs,
        # 3.3 ms, w dt = 0.6, and the sine's 20 per period)
        assert amp == pytest.approx(abs(g), rel=5e-3)
        assert ph == pytest.approx(g_phase, abs=1.5)
    f0, a0, p0 = r["frequency"][0], r["amplitude"][0], r["phase_deg"][0]
    lag = -math.degrees(2 * math.pi * f0 * tau)
    at = {f: (a, p) for f, a, p in zip(r["frequency"], r["amplitude"], r["phase_deg"])}
    slope = math.log(at[30.0][0] / at[3.0][0]) / math.log(10.0)  # 3 and 30 Hz: CI and full runs
    first_order = -math.degrees(math.atan(2 * math.pi * 30.0 * tau))
    print(f"bode: tau {tau:.4f} s, at {f0:g} Hz {a0 / abs(s_inf):.5f} s_inf, {p0:.3f} deg ({lag:.3f})")
    print(f"bode: slope {slope:.3f}, phase at 30 Hz {at[30.0][1]:.2f} deg (first order {first_order:.2f})")
    assert a0 == pytest.approx(abs(s_inf), rel=1e-2)  # measured 2.5e-3 at 0.3 Hz (CI), 4e-5 at 0.1 Hz
    assert p0 == pytest.approx(lag, rel=0.02)  # measured
    assert slope == pytest.approx(-0.5, abs=0.2)  # measured -0.58 (3 to 30 Hz)
    assert at[30.0][1] == pytest.approx(-45.0, abs=15.0)  # measured -55.8 (first order: -82)
    _figure(out / "bode.png")


CHECKS = {name: globals()[f"check_{name}"] for name in SCRIPTS}


@pytest.mark.parametrize("name", SCRIPTS)
def test_demo_script_serial(serial, name):
    CHECKS[name](serial(name))


def _numbers(cwd: Path) -> dict:
    """Every summary.json the demo wrote: {relative path: (gel centre values, V/V0)}."""
    found = {}
    for p in sorted((cwd / "out").rglob("summary.json")):
        s = _summary(p)
        found[str(p.relative_to(cwd))] = (s["gel_center"], s["swelling_ratio"])
    return found


@pytest.mark.mpi
@pytest.mark.parametrize("name", PARALLEL)
def test_demo_script_two_ranks(serial, name, tmp_path, monkeypatch):
    """Under mpirun -n 2 the demo prints once, shows the same physics and the serial numbers."""
    stdout = run_script(name, tmp_path, mpi=True, monkeypatch=monkeypatch)
    assert sum(ln.startswith("figure") for ln in stdout.splitlines()) == 1  # rank 0 prints
    CHECKS[name](tmp_path)
    ser, par = _numbers(serial(name)), _numbers(tmp_path)
    assert list(ser) == list(par)
    for key, ((gc_s, q_s), (gc_p, q_p)) in zip(ser, zip(ser.values(), par.values())):
        for sp, v in gc_s.items():
            assert gc_p[sp] == pytest.approx(v, rel=1e-7), (key, sp)
        if q_s is not None:
            assert q_p == pytest.approx(q_s, rel=1e-7), key
