# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # The bending strip's Bode plot (chemo-electro-mechanical level)
#
# What actuator people measure: a sine current i(t) = i0 sin(2 pi f t) through the strip of
# [demo_bending.py](demo_bending.py), and its tip deflection after the transient,
# w(t) = i0 |G| sin(2 pi f t + arg G), against the frequency f. The current polarises the
# strip's faces (salt depleted at y-, piled up at y+), the faces swell differently and the
# strip bends; the polarisation takes the ions' time through the strip, h^2/D = 0.1 s
# (h = 0.1 mm, D = 1e-7 m^2/s), so the strip follows a slow drive fully and a fast one only
# partly and late.
#
# At small currents the strip is a linear system: its response to any drive is the
# superposition of its step response s(t) (the deflection per unit current under a step
# i0 at t = 0, s(0) = 0, s -> s_inf). The frequency response follows from the step
# response alone (the Fourier transform of the impulse response s'):
#
#     G(f) = s_inf + i w int_0^inf (s(t) - s_inf) exp(-i w t) dt,   w = 2 pi f,
#
# so that G -> s_inf (the quasi-static, step response) for f -> 0, with a phase lag w tau,
# tau = int_0^inf (1 - s/s_inf) dt the step's mean response time (G = s_inf (1 - i w tau) +
# O(w^2), for any linear system). At high frequency the salt the current displaces stays
# within sqrt(D/w) of the faces; its amount is the current's time integral: |G| ~ 1/f and a
# phase of -90 deg. In between the response is diffusion-limited: a semi-infinite diffusion
# (the Warburg impedance) gives a slope of -1/2 and -45 deg, a single time constant tau
# (the first-order model with the step's tau) -1 and -atan(w tau).
#
# The scene: [bode.toml](bode.toml), the strip of [bending.toml](bending.toml) under a sine
# current density of 0.1 A/m^2 at y- (-0.1 at y+). The demo runs it at seven frequencies from
# 0.1 to 100 Hz and under a step of the same amplitude; for each frequency it fits
# a + b t + A sin(w t) + B cos(w t) to the tip deflection of the last two periods
# (G = (A + i B) / i0; the line takes the transient's tail). Under `CI=true` it runs three
# frequencies (0.3, 3, 30 Hz).

# %%
import json
import math
import os
from pathlib import Path

import numpy as np
from scipy.integrate import trapezoid

import gelfem

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_bode"
CI = bool(os.environ.get("CI"))
FREQUENCIES = (0.3, 3.0, 30.0) if CI else (0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)  # Hz
I0 = 0.1  # A/m^2
FIT_PERIODS = 2
TRANSIENT = 0.1  # s: the runs last FIT_PERIODS periods after at least this
STEP_END = 0.3  # s: the step response is steady (to 4e-4) by then
STEP_DT = 0.1 / FREQUENCIES[-1]  # s: its longest slab resolves the highest frequency


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


def electrodes(waveform: str, f: float | None = None) -> list[dict]:
    extra = {"frequency": f} if f is not None else {}
    return [
        {"boundary": b, "kind": "reversible", "waveform": waveform, "amplitude": a, **extra}
        for b, a in (("y-", I0), ("y+", -I0))
    ]


def tip(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t, tip deflection since t = 0) of a run's history."""
    rows = np.genfromtxt(path / "history.csv", delimiter=",", names=True)
    return rows["t_s"], rows["tip_deflection_m"] - rows["tip_deflection_m"][0]


def fitted_response(t: np.ndarray, w: np.ndarray, f: float) -> complex:
    """G = (A + i B) / i0 of a + b t + A sin(wt) + B cos(wt) fitted to the last periods."""
    om = 2 * math.pi * f
    last = t >= t[-1] - FIT_PERIODS / f - 1e-12
    tt = t[last]
    basis = np.column_stack([np.ones_like(tt), tt, np.sin(om * tt), np.cos(om * tt)])
    coef = np.linalg.lstsq(basis, w[last], rcond=None)[0]
    return complex(coef[2], coef[3]) / I0


def step_response(t: np.ndarray, s: np.ndarray, f: float) -> complex:
    """G(f) from the step response per unit current s(t) (steady at its last time)."""
    om = 2 * math.pi * f
    fine = np.linspace(0.0, t[-1], 200001)
    ds = np.interp(fine, t, s) - s[-1]
    return complex(s[-1] + 1j * om * trapezoid(ds * np.exp(-1j * om * fine), fine))


def run_sine(f: float) -> Path:
    out = OUT / f"f{f:g}"
    end = (FIT_PERIODS + math.ceil(TRANSIENT * f + 1e-9)) / f
    gelfem.run(DEMOS / "bode.toml", out, {"electrodes": electrodes("sine", f), "time.end": end})
    return out


# %% [markdown]
# ## Run

# %%
step = {"electrodes": electrodes("step"), "time.end": STEP_END, "time.dt_max": STEP_DT}
gelfem.run(DEMOS / "bode.toml", OUT / "step", step)
runs = {f: run_sine(f) for f in FREQUENCIES}

# %% [markdown]
# ## The result
#
# Amplitude and phase of the tip deflection per unit current, from the sine runs and from
# the step response, and the high-frequency slope between the two highest frequencies.


# %%
if rank0():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ts, ss = tip(OUT / "step")
    s_inf = ss[-1] / I0
    f_all = np.geomspace(FREQUENCIES[0] / 2, FREQUENCIES[-1] * 2, 60)
    ref = np.array([step_response(ts, ss / I0, f) for f in f_all])
    g = np.array([fitted_response(*tip(runs[f]), f) for f in FREQUENCIES])
    g_step = np.array([step_response(ts, ss / I0, f) for f in FREQUENCIES])
    phase = np.degrees(np.angle(g / s_inf))  # relative to the step's (its sign: towards y-)
    phase_step = np.degrees(np.angle(g_step / s_inf))
    slope = math.log(abs(g[-1]) / abs(g[-2])) / math.log(FREQUENCIES[-1] / FREQUENCIES[-2])
    result = {
        "s_inf": float(s_inf),
        "frequency": list(FREQUENCIES),
        "amplitude": [float(v) for v in np.abs(g)],
        "phase_deg": [float(v) for v in phase],
        "step_amplitude": [float(v) for v in np.abs(g_step)],
        "step_phase_deg": [float(v) for v in phase_step],
        "high_frequency_slope": slope,
    }
    (OUT / "bode_result.json").write_text(json.dumps(result, indent=1) + "\n")
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
    a1.loglog(f_all, np.abs(ref) * 1e9, "-", color="0.6", label="from the step response")
    a1.loglog(FREQUENCIES, np.abs(g) * 1e9, "o", label="sine runs")
    a1.axhline(abs(s_inf) * 1e9, ls=":", color="0.6", label="quasi-static (step)")
    a1.set_ylabel("|w_tip| / i0 [nm m^2/A]")
    a1.legend()
    a2.semilogx(f_all, np.degrees(np.angle(ref / s_inf)), "-", color="0.6")
    a2.semilogx(FREQUENCIES, phase, "o")
    a2.axhline(-45, ls=":", color="0.6")
    a2.set_xlabel("f [Hz]")
    a2.set_ylabel("phase [deg]")
    fig.tight_layout()
    fig.savefig(OUT / "bode.png", dpi=120)
    for f, v, p, vs, ps in zip(FREQUENCIES, np.abs(g), phase, np.abs(g_step), phase_step):
        print(f"f = {f:g} Hz: |G| {v:.4e} m^3/A ({vs:.4e} from the step), phase {p:.1f} deg ({ps:.1f})")
    print(f"quasi-static {abs(s_inf):.4e} m^3/A; slope at high frequency {slope:.3f}")
    print(f"figure: {OUT / 'bode.png'}")

# %% [markdown]
# ![Bode plot of the tip deflection](figures/bode.png)
#
# Measured (dolfinx 0.5.2, 2026-12-25), the tip deflection per unit current density
# (|w_tip| / i0 in m^3/A; the strip bends towards y-, the electrode the current enters at):
#
# | f [Hz] | 0.1 | 0.3 | 1 | 3 | 10 | 30 | 100 |
# |---|---|---|---|---|---|---|---|
# | sine runs: \|G\| [1e-8 m^3/A] | 11.957 | 11.927 | 11.600 | 9.496 | 4.451 | 2.498 | 1.022 |
# | from the step response | 11.953 | 11.923 | 11.602 | 9.495 | 4.451 | 2.500 | 1.024 |
# | sine runs: phase [deg] | -1.33 | -4.00 | -13.05 | -33.92 | -52.72 | -55.69 | -75.41 |
# | from the step response | -1.33 | -3.98 | -13.03 | -33.92 | -52.75 | -55.84 | -75.91 |
#
# * The sine runs are the response the step predicts: to 4e-4 in amplitude and 0.035 deg
#   in phase up to 10 Hz, 2e-3 and 0.5 deg at 100 Hz (the step's slabs of 1 ms: w dt = 0.6).
# * Quasi-static below 1 Hz: the step's deflection is 1.1956e-7 m^3/A (12 nm at 0.1 A/m^2),
#   the 0.1 Hz amplitude within 4e-5 of it; the lag is w tau with tau = 0.0369 s (-1.333 deg
#   at 0.1 Hz against -1.328 deg).
# * Diffusion-limited from 3 to 30 Hz: a slope of -0.58 and a phase of -53 to -56 deg, near
#   the Warburg -1/2 and -45 deg and far from the first-order model's (-82 deg at 30 Hz).
# * Above 30 Hz (sqrt(D/w) = 13 um at 100 Hz, an eighth of the thickness, near the widened
#   Debye length of 10 um) the phase falls on towards -90 deg, the slope steepens (-0.74
#   from 30 to 100 Hz) towards -1.
#
# `tests/test_demo_scripts.py` checks the shortened run (0.3, 3, 30 Hz): each frequency
# against the transform of the step response, written in the test (1.2e-3 and 0.47 deg at
# 30 Hz, where the step's slabs are 3.3 ms), the 0.3 Hz amplitude against the step's (2.5e-3:
# the physical fall-off) and its lag against w tau (0.3 %), and the 3-30 Hz slope and phase
# against the Warburg values.
