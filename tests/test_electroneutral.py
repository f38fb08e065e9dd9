"""Electroneutral gel-only level against independent results: the slab diffusion series, the
Donnan state of any valences, the Debye-resolved chemo-electric level on the same scene (1D
with unequal D, a 2:1 salt, and 2D), the chemo-electric outputs, serial = 2 ranks, bad input."""

import csv
import dataclasses
import json

import numpy as np
import pytest

import closed_forms as ref
from conftest import run_cli, run_mpi
from gelfem import scene as scn

UNEQUAL = [{"name": "Na", "z": 1, "D": 6.65e-8}, {"name": "Cl", "z": -1, "D": 1.015e-7}]
TWO_ONE = [{"name": "Ca", "z": 2, "D": 7.9e-8}, {"name": "Cl", "z": -1, "D": 1.015e-7}]


def geo(dim, bath):
    if dim == 1:
        return {
            "dim": 1,
            "bath": [bath],
            "gel": [0.005],
            "symmetry": "half",
            "growth": 1.3,
            "bulk_size": 5e-5,
        }
    return {
        "dim": 2,
        "bath": [bath] * 2,
        "gel": [0.005] * 2,
        "symmetry": "quarter",
        "growth": 1.6,
        "bulk_size": 2.5e-4,
    }


def scene(model, dim=1, species=None, bath=0.015, **over):
    d = {
        "model": model,
        "geometry": geo(dim, bath),
        "time": {"scheme": "dG1"},
        "output": {"xdmf": False, "png": False},
    }
    if species:
        d["species"] = species
    for k, v in over.items():
        d.setdefault(k, {}).update(v)
    return scn.parse(d)


def gel_only(s):
    """The gel-only problem of a scene, in its Donnan reference state (the initial bath)."""
    from gelfem.fem import problem as ce
    from gelfem.fem.mesh import load_mesh

    p = ce.build(s, load_mesh(s))
    ce.donnan_guess(p, s.bath.salt_initial)
    return p


def electroneutral_history(s, end, tol, dt_max, dt0=1e-3):
    from gelfem.fem import problem as ce
    from gelfem.fem.output import probes
    from gelfem.fem.stepping.march import march

    s = scn.validate(dataclasses.replace(s, model="electroneutral"))
    p = gel_only(s)
    ce.exchange_bath(p, s.bath.salt_initial, s.bath.salt)
    forms = probes.gel_forms(p)
    centre = probes.FieldProbe(p, np.zeros(s.geometry.dim))
    rows = []
    for st in march(p, end, dt0, dt_max, tol, 2000):
        c = np.exp(p.log_concentrations(centre.values())) * p.scales.concentration
        rows.append([st.t, *probes.gel_average(p, forms), *c])
    return np.array(rows)


def chemo_electric_history(s, end, tol, dt_max, mixing, dt0=1e-3):
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.stepping.march import march
    from gelfem.fem.output import probes
    from gelfem.fem.mesh import load_mesh

    p = ce.build(s, load_mesh(s), bath_mixing=mixing)
    ce.set_bath(p, s.bath.salt_initial)
    ce.donnan_guess(p, s.bath.salt_initial)
    sol = equilibrium_solver(p)
    assert sol.solve().converged
    sol.destroy()
    forms = probes.gel_forms(p)
    centre = probes.NodeProbe(p.W1, np.zeros(s.geometry.dim))
    ce.set_bath(p, s.bath.salt)
    ce.exchange_bath(p, s.bath.salt_initial, s.bath.salt)
    rows = []
    for st in march(p, end, dt0, dt_max, tol, 2000):
        rows.append(
            [
                st.t,
                *probes.gel_average(p, forms),
                *np.exp(centre.values(p.w1, p.nf)[: p.ns]) * p.scales.concentration,
            ]
        )
    return np.array(rows)


def worst_relative(a, b, t_min=0.1):
    """Largest relative difference of every column of a against b (interpolated in log t)."""
    m = a[:, 0] >= t_min
    out = []
    for k in range(1, a.shape[1]):
        bk = np.interp(np.log(a[m, 0]), np.log(b[:, 0]), b[:, k])
        out.append(float(np.max(np.abs(a[m, k] - bk) / np.abs(bk))))
    return out


@pytest.mark.parametrize(
    "dim,species,end,tol,limit",
    [
        (1, UNEQUAL, 300.0, 2e-4, 1e-4),  # measured 1.1e-5
        (1, TWO_ONE, 300.0, 2e-4, 1e-4),  # measured 9.7e-6
        (2, UNEQUAL, 100.0, 1e-3, 1.5e-4),  # measured 1.5e-5
    ],
)
def test_histories_match_the_chemo_electric_level(dim, species, end, tol, limit):
    """Same gel, same time control; the chemo-electric bath is a thin, well-mixed shell
    (0.3 mm, diffusivity x 1e4) held at the new salt by its outer boundary, i.e. the ideal
    bath the electroneutral level assumes. Its gel mesh is graded to Debye/4 like the
    electroneutral one (same segments), so what differs is the double layer only: its charge
    is ~Debye/gel ~ 4e-6 of the gel's, and the measured differences (1e-5, largest for the
    minority ion) are of that order, far below the 1e-3 target."""
    from gelfem.geometry.box import smallest_debye

    s = scene("chemo-electric", dim, species, bath=0.0056, time={"end": end, "tolerance": tol})
    s = s.with_(geometry={"interface_size": smallest_debye(s) / 4})
    a = electroneutral_history(s, end, tol, 50.0)
    b = chemo_electric_history(s, end, tol, 50.0, mixing=1e4)
    errs = worst_relative(a, b)
    assert max(errs) < limit, errs
    # not trivial: the gel lost a good part of its minority ions
    assert a[-1, 2] < 0.5 * a[0, 2]


def test_gel_mean_follows_the_slab_diffusion_series():
    """Equal D: with the fixed charge uniform, electroneutrality makes grad psi ~ grad c
    coupled so that Cl- obeys plain diffusion with the Donnan value on the face."""
    s = scene("electroneutral", geometry={"bulk_size": 2.5e-5})
    a = electroneutral_history(s, 400.0, 1e-3, 10.0)
    c0 = ref.donnan_1to1(2.0, 2.0)["c_minus"]
    c1 = ref.donnan_1to1(1.0, 2.0)["c_minus"]
    m = a[:, 0] > 5.0
    exact = np.array([c1 + (c0 - c1) * ref.slab_remaining(1e-7, 0.0025, t) for t in a[m, 0]])
    assert np.max(np.abs(a[m, 2] - exact)) / (c0 - c1) < 2.5e-4  # measured 2.5e-5


def test_every_node_is_electroneutral_during_the_transient():
    """The level's potential row is electroneutrality node by node (lumped): while a 2:1 salt
    leaves the 1D gel (steep profiles at 1 s), every node holds 2 c_Ca - c_Cl = c_A to
    Newton's tolerance (reached 4.5e-9 of c_A); a consistent (unlumped) charge row smears it over
    neighbouring nodes."""
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march

    s = scene("electroneutral", 1, TWO_ONE, geometry={"bulk_size": 1e-4})
    p = gel_only(s)
    ce.exchange_bath(p, 2.0, 1.0)
    worst = 0.0
    for st in march(p, 1.0, 1e-3, 0.5, 2e-3, 200):
        c = np.exp(p.log_concentrations(p.values())) * p.scales.concentration
        worst = max(worst, float(np.abs(2 * c[:, 0] - c[:, 1] - 2.0).max()) / 2.0)
    print(f"worst nodal charge: {worst:.3g} of c_A")
    assert st.t == pytest.approx(1.0) and worst < 5e-8
    assert c[:, 1].min() < 0.9 * c[:, 1].max()  # not trivial: a steep profile


def test_steady_state_is_donnan_for_a_two_one_salt_everywhere():
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march

    s = scene("electroneutral", 2, TWO_ONE, geometry={"bulk_size": 5e-4})
    p = gel_only(s)
    ce.exchange_bath(p, 2.0, 1.0)
    for st in march(p, 1e5, 1e-3, 2e4, 1e-2, 300):
        pass
    c_gel, _ = ref.salt_donnan("CaCl2", 1.0, 2.0)  # the polynomial root, not gelfem's solver
    c = np.exp(p.log_concentrations(p.values())) * p.scales.concentration
    assert np.abs(c / np.array(c_gel) - 1).max() < 1e-9
    assert st.t == pytest.approx(1e5)


def _write(tmp_path, text, name):
    f = tmp_path / name
    f.write_text(text)
    return f


EN_1D = """model = "electroneutral"
[geometry]
dim = 1
bath = [0.015]
gel = [0.005]
symmetry = "half"
bulk_size = 1.0e-4
[time]
end = {end}
tolerance = 2e-3
[output]
png = false
"""


def test_outputs_have_the_chemo_electric_keys_and_the_physical_values(tmp_path):
    """The electroneutral run's summary has every key of the chemo-electric one and the same
    history columns; its values are the physics', from closed_forms: after 5 s (equal D) the
    gel-mean and centre Cl- follow the slab's diffusion series with the Donnan value of the new
    bath on the face, the centre is electroneutral, the surface is at the new bath's Donnan
    potential and the interface estimate is Ohshima's; the chemo-electric run's centre is
    still the initial Donnan state after 10 ms (diffusion reaches 30 um of 2.5 mm)."""
    f = _write(tmp_path, EN_1D.format(end=5.0), "en.toml")
    p = run_cli(["run", f, "--out", tmp_path / "en"])
    assert p.returncode == 0, p.stderr[-2000:]
    g = _write(
        tmp_path,
        EN_1D.format(end=0.01)
        .replace("electroneutral", "chemo-electric")
        .replace("bulk_size = 1.0e-4", "bulk_size = 1.0e-3\ngrowth = 2.0"),
        "ce.toml",
    )
    q = run_cli(["run", g, "--out", tmp_path / "ce"])
    assert q.returncode == 0, q.stderr[-2000:]
    a = json.loads((tmp_path / "en" / "summary.json").read_text())
    b = json.loads((tmp_path / "ce" / "summary.json").read_text())
    assert set(b) <= set(a)
    assert a["model"] == "electroneutral" and a["interface_potential_estimated"] is True
    heads = [next(csv.reader(open(tmp_path / d / "history.csv"))) for d in ("en", "ce")]
    assert heads[0] == heads[1]
    rt_f = ref.R * 293.0 / ref.F
    old, new = ref.donnan_1to1(2.0, 2.0), ref.donnan_1to1(1.0, 2.0)
    change = old["c_minus"] - new["c_minus"]
    T = 1e-7 * 5.0 / 0.0025**2
    mean = new["c_minus"] + change * ref.slab_remaining(1.0, 1.0, T)
    centre = new["c_minus"] + change * ref.slab_profile(0.0, T)
    errs = (a["gel_mean"]["Cl"] - mean) / change, (a["gel_center"]["Cl"] - centre) / change
    print("electroneutral at 5 s against the slab series (of the change):", errs)
    assert np.abs(errs).max() < 1.2e-3  # measured 4.0e-4, 3.8e-4 (0.5.2; x3 for 0.9.0)
    assert a["gel_center"]["Na"] - a["gel_center"]["Cl"] == pytest.approx(2.0, rel=1e-12)
    assert a["surface_donnan_potential"] == pytest.approx(new["psi"], rel=1e-12)  # reached 2e-16
    y0 = ref.interface_potential((1, -1), (1.0, 1.0), 2.0)[1]
    assert a["interface_potential"] == pytest.approx(y0 * rt_f, rel=1e-12)  # reached 3e-16
    assert [b["gel_center"]["Na"], b["gel_center"]["Cl"]] == pytest.approx(
        [old["c_plus"], old["c_minus"]], rel=1e-12
    )  # reached 4e-16
    assert (tmp_path / "en" / "fields.xdmf").is_file()


@pytest.mark.mpi
def test_serial_equals_two_ranks(tmp_path):
    text = (
        EN_1D.format(end=20.0)
        .replace("dim = 1", "dim = 2")
        .replace("[0.015]", "[0.015, 0.015]")
        .replace("[0.005]", "[0.005, 0.005]")
        .replace('"half"', '"quarter"')
        .replace("1.0e-4", "2.5e-4")
    )
    f = _write(tmp_path, text, "en2.toml")
    p = run_cli(["run", f, "--out", tmp_path / "ser"])
    assert p.returncode == 0, p.stderr[-2000:]
    run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / "par"])
    a = json.loads((tmp_path / "ser" / "summary.json").read_text())
    b = json.loads((tmp_path / "par" / "summary.json").read_text())
    for k in ("Na", "Cl"):
        assert a["gel_center"][k] == pytest.approx(b["gel_center"][k], rel=1e-8)
        assert a["gel_mean"][k] == pytest.approx(b["gel_mean"][k], rel=1e-8)
    assert a["steps"] == b["steps"]
    assert a["gel_mean"]["Cl"] < 1.0  # the transient is under way


@pytest.mark.parametrize(
    "key,value,match",
    [
        ("gel.permeability", "0.0", "gel.permeability"),
        ("gel.permeability", "-1e-14", "gel.permeability"),
        ("gel.permeability", "nan", "gel.permeability"),
        ("gel.permeability", "inf", "gel.permeability"),
    ],
)
def test_bad_permeability_exits_2(tmp_path, key, value, match):
    f = _write(
        tmp_path,
        EN_1D.format(end=1.0).replace("model = \"electroneutral\"", "model = \"porous-media\"")
        + f"[gel]\npermeability = {value}\n",
        "bad.toml",
    )
    p = run_cli(["check", f])
    assert p.returncode == 2
    assert match in p.stderr and len(p.stderr.strip().splitlines()) == 1
