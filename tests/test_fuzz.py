"""Issue 14: property-based fuzzing of scene files. Every generated scene - any key of any
section, values of the right type, at the edges (0, negative, 1e308, NaN, inf, 2^63, 5e-324)
and of the wrong type, unknown keys, garbage bytes - goes through `gelfem check` (in-process,
fast) and ends with exit 0 or 2 (one error line), never a traceback; a sample of tiny 1D
scenes goes through `gelfem run` and ends with 0, 2 or 3."""

from __future__ import annotations

import dataclasses
import json
import math
import os

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from gelfem import levels  # noqa: E402
from gelfem import scene as scn  # noqa: E402
from conftest import ROOT, toml_key, toml_value  # noqa: E402
from hostile import cli  # noqa: E402

CI = bool(os.environ.get("CI"))
N_CHECK = int(os.environ.get("GELFEM_FUZZ_EXAMPLES", 400 if CI else 300))
N_RUN = 12

EDGE_FLOATS = [
    0.0,
    -0.0,
    -1.0,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    -math.inf,
    5e-324,
    1e-300,
    1e300,
    2.0**63,
    1e-12,
    0.5,
]
EDGE_INTS = [0, -1, 1, 2, 2**31, 2**63 - 1, -(2**63), 10**6, 3]
JUNK = st.one_of(
    st.text(max_size=12),
    st.booleans(),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.text("abc", min_size=1, max_size=3), st.integers(), max_size=2),
    st.sampled_from(["nan", "1e308", "", "\x00", "../../etc", "quad", "log", "dG1"]),
)


def _mostly(good, *bad, p_bad: float = 0.3):
    """``good`` most of the time, else one of ``bad``: most scenes get past the first key."""
    cut = int(100 * p_bad)
    return st.integers(0, 99).flatmap(lambda k: st.one_of(*bad) if 40 <= k < 40 + cut else good)


def _rarely():
    return st.integers(0, 99).map(lambda k: 50 <= k < 55)


def _number(default: float):
    near = [default * f for f in (0.5, 1.0, 1.0, 2.0, 1.1)] if default else [0.1, 1.0]
    return _mostly(
        st.sampled_from(near),
        st.sampled_from(EDGE_FLOATS),
        st.floats(allow_nan=True),
        st.integers(-(2**70), 2**70),
    )


def _value(f: dataclasses.Field):
    ann = str(f.type)
    default = None if f.default is dataclasses.MISSING else f.default
    if "tuple[float" in ann:
        good = list(default) if default else [0.015]
        return _mostly(st.just(good), st.lists(_number(0.01), max_size=4), JUNK)
    if "tuple[tuple" in ann:
        opts = st.dictionaries(
            st.sampled_from(
                [
                    "snes_type",
                    "ksp_type",
                    "pc_type",
                    "snes_linesearch_type",
                    "ksp_rtol",
                    "snes_max_it",
                    "bogus_option",
                    "pc_factor_mat_solver_type",
                ]
            ),
            st.one_of(
                st.sampled_from(["garbage", "newtonls", "gmres", "lu", "bt", "mumps", "1e-8", "abc"]),
                st.integers(-5, 10**10),
                _number(1e-8),
                st.booleans(),
            ),
            max_size=3,
        )
        return _mostly(opts, JUNK)
    if ann.startswith("bool"):
        return _mostly(st.booleans(), JUNK)
    if ann.startswith("int"):
        good = default if isinstance(default, int) and not isinstance(default, bool) else 1
        return _mostly(
            st.sampled_from([good, good, good + 1, max(good // 2, 1)]),
            st.sampled_from(EDGE_INTS),
            st.integers(-(2**64), 2**64),
            _number(1.0),
            JUNK,
        )
    if ann.startswith("str"):
        return _mostly(
            st.sampled_from(
                [
                    "quad",
                    "simplex",
                    "hex",
                    "none",
                    "half",
                    "quarter",
                    "eighth",
                    "log",
                    "concentration",
                    "dG0",
                    "dG1",
                    "dG2",
                    "lu",
                    "iterative",
                    "free",
                    "walls",
                    "timoshenko",
                ]
            ),
            st.text(max_size=8),
            JUNK,
        )
    return _mostly(_number(default if isinstance(default, float) else 1.0), JUNK)


SECTIONS = {name: cls for name, cls in scn._SECTIONS.items()}
DEMOS_1D = ROOT / "demos" / "fixed_domain_1d.toml"


@st.composite
def scene_data(draw):
    data = {"model": draw(_mostly(st.sampled_from(levels.names()), JUNK, p_bad=0.05))}
    for name, cls in SECTIONS.items():
        if draw(st.booleans()):
            fields = [f for f in dataclasses.fields(cls)]
            chosen = draw(st.lists(st.sampled_from(fields), max_size=4, unique_by=lambda f: f.name))
            table = {f.name: draw(_value(f)) for f in chosen}
            if name == "geometry" and "mesh" in table and isinstance(table["mesh"], str):
                table["mesh"] = draw(st.sampled_from(["", "/", "missing.msh", table["mesh"]]))
            if draw(_rarely()):
                table[draw(st.text("xyz_", min_size=1, max_size=5))] = 1
            data[name] = table
    if draw(st.booleans()):
        sp = st.fixed_dictionaries(
            {
                "name": st.one_of(st.sampled_from(["Na", "Cl", "Ca", "K"]), st.text(max_size=5)),
                "z": st.one_of(st.sampled_from(EDGE_INTS + [1, -1, 2, -2]), JUNK),
                "D": _number(1e-7),
            },
            optional={"stoichiometry": _number(1.0)},
        )
        data["species"] = draw(_mostly(st.lists(sp, min_size=1, max_size=4), JUNK, p_bad=0.1))
    if draw(_rarely()):
        data[draw(st.text("abc", min_size=1, max_size=4))] = draw(JUNK)
    return data


# ---------------------------------------------------------------- TOML writer (tests only)
def to_toml(data: dict) -> str:
    lines, tables = [], []
    for k, v in data.items():
        if k == "species" and isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for sp in v:
                tables.append("[[species]]")
                tables += [f"{toml_key(a)} = {toml_value(b)}" for a, b in sp.items()]
        elif isinstance(v, dict) and k in SECTIONS:
            tables.append(f"[{k}]")
            tables += [f"{toml_key(a)} = {toml_value(b)}" for a, b in v.items()]
        else:
            lines.append(f"{toml_key(k)} = {toml_value(v)}")
    return "\n".join(lines + tables) + "\n"


def _assert_clean(rc, err, allowed):
    assert rc in allowed, (rc, err[-3000:])
    assert "Traceback" not in err
    if rc == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("gelfem: error: "), err


@pytest.mark.timeout(170)
@settings(
    max_examples=N_CHECK,
    deadline=None,
    derandomize=CI,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    data=scene_data(),
    garbage=_mostly(st.none(), st.binary(min_size=1, max_size=40), p_bad=0.1),
    where=st.sampled_from(["prefix", "suffix", "replace"]),
)
def test_fuzz_check(data, garbage, where, tmp_path):
    text = to_toml(data).encode()
    if garbage is not None:
        text = {"prefix": garbage + text, "suffix": text + garbage, "replace": garbage}[where]
    f = tmp_path / "fuzz.toml"
    f.write_bytes(text)
    rc, _, err = cli("check", f)
    hypothesis.event(f"exit {rc}: {err.split(':')[2].strip() if rc == 2 else 'valid'}")
    _assert_clean(rc, err, (0, 2))


# ---------------------------------------------------------------- a sample through `run`
BASE = {
    "model": "chemo-electric",
    "geometry": {
        "dim": 1,
        "bath": [0.015],
        "gel": [0.005],
        "symmetry": "half",
        "growth": 1.5,
        "bulk_size": 5e-4,
    },
    "time": {"end": 1.0, "dt_max": 0.5, "max_slabs": 60},
    "output": {"xdmf": True, "png": False, "every": 10},
}
RUN_KEYS = {
    "gel": ["fixed_charge", "shear_modulus", "chi"],
    "bath": ["salt", "salt_initial"],
    "physics": ["temperature", "permittivity_scaling"],
    "time": ["scheme", "tolerance", "dt_initial", "adaptive"],
    "numerics": ["variable", "degree", "newton_max_it", "petsc", "lumped"],
}


@st.composite
def run_scene(draw):
    data = json.loads(json.dumps(BASE))
    data["model"] = draw(st.sampled_from(["chemo-electric", "statistical", "chemo-electro-mechanical"]))
    for section, keys in RUN_KEYS.items():
        cls = SECTIONS[section]
        fmap = {f.name: f for f in dataclasses.fields(cls)}
        for k in draw(st.lists(st.sampled_from(keys), max_size=1)):
            data.setdefault(section, {})[k] = draw(_value(fmap[k]))
    return data


@pytest.mark.timeout(400)
@settings(
    max_examples=N_RUN,
    deadline=None,
    derandomize=CI,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=run_scene())
def test_fuzz_run_sample(data, tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    f = d / "fuzz.toml"
    f.write_text(to_toml(data))
    rc, _, err = cli("run", f, "--out", d / "out")
    hypothesis.event(f"run exit {rc}: {err.split(':')[2].strip() if rc == 2 else data['model']}")
    _assert_clean(rc, err, (0, 2, 3))
    if rc in (0, 3):
        s = json.loads(
            (d / "out" / "summary.json").read_text(),
            parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"),
        )
        assert s["status"] == ("complete" if rc == 0 else "incomplete")


def test_toml_writer_round_trips():
    import tomllib

    d = {"model": "x", "gel": {"chi": math.inf, "a": [1, 2.5]}, "numerics": {"petsc": {"k": "v"}}}
    assert tomllib.loads(to_toml(d))["numerics"]["petsc"] == {"k": "v"}
    assert tomllib.loads(to_toml(d))["gel"]["chi"] == math.inf


# ---------------------------------------------------------------- hand-built Scenes (issue 38)
PY_JUNK = st.one_of(
    JUNK,
    st.none(),
    st.floats(allow_nan=True),
    st.integers(-(2**70), 2**70),
    st.tuples(st.floats(), st.floats()),
    st.just(10**5000),
    st.sampled_from(["a\x00.msh", (("ksp_type", "gmres"),), ((1, 2, 3),), object()]),
)


@st.composite
def built_scene(draw):
    """A valid scene changed in Python: some fields replaced by values of any type, maybe a
    whole section by junk, maybe through Scene.with_."""
    base = scn.load(DEMOS_1D)
    how = draw(st.sampled_from(["replace", "with_", "section"]))
    name = draw(st.sampled_from(sorted(SECTIONS)))
    section = getattr(base, name)
    fields = {f.name: f for f in dataclasses.fields(section)}
    chosen = draw(st.lists(st.sampled_from(sorted(fields)), min_size=1, max_size=3, unique=True))
    values = {k: draw(st.one_of(_value(fields[k]), PY_JUNK)) for k in chosen}
    if how == "with_":
        if draw(_rarely()):
            values[draw(st.text("xyz", min_size=1, max_size=3))] = 1
        return lambda: base.with_(**{name: values})
    if how == "section":
        junk = draw(PY_JUNK)
        return lambda: dataclasses.replace(base, **{name: junk})
    return lambda: dataclasses.replace(base, **{name: dataclasses.replace(section, **values)})


@pytest.mark.timeout(170)
@settings(max_examples=N_CHECK, deadline=None, derandomize=CI, suppress_health_check=[HealthCheck.too_slow])
@given(make=built_scene())
def test_fuzz_hand_built_scenes(make):
    """A Scene built or changed in Python is checked as a file is: SceneError naming a key,
    or a scene whose start-up checks pass, never another exception (issue 38 item 4)."""
    from gelfem import api, guard

    try:
        s = api.scene_of(make())
    except scn.SceneError as err:
        hypothesis.event(f"SceneError: {str(err).split(':')[0]}")
        return
    hypothesis.event("valid")
    try:
        guard.preflight(s, "check")
    except scn.SceneError:
        pass


# ---------------------------------------------------------------- edited checkpoints (issue 38)
def _valid_checkpoint(kind: str):
    """A whole checkpoint (meta and arrays) of each kind, for the 1D demo scene."""
    import numpy as np

    from gelfem import checkpoints

    s = scn.load(DEMOS_1D)
    meta = checkpoints.header(s, kind)
    rows = [[0.0, 0.0, 0, 0], [0.5, 0.5, 3, 1], [1.0, 0.5, 2, 0]]
    meta.update(t=1.0, steps=2, rows=rows)
    arrays = {}
    if kind == "discrete-element":
        meta.update(energy=0.0, mechanical_steps=10, coupling_iterations=2, snaps={"0": 0.0})
        names = [f"chem_{n}" for n in ("c", "phi", "c_fixed", "volume")]
        names += [f"state_{n}" for n in ("x", "theta", "v", "w", "F", "M")] + [
            "snap0_x",
            "snap0_c",
            "snap0_cA",
        ]
        arrays = {n: np.ones((4, 2)) for n in names}
    else:
        meta.update(dt=0.5, newton=5, linear_solves=1, min_concentration=0.4)
        if kind == "field":
            meta["header"] = ["t [s]", "dt [s]", "newton_iterations", "jacobians"]
        arrays = {"x": np.zeros((5, 3)), "w": np.ones((5, 3))}
    return s, checkpoints.Saved(meta, arrays)


JSONISH = st.recursive(
    st.one_of(
        st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(allow_nan=True), st.text(max_size=6)
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=3), inner, max_size=3)
    ),
    max_leaves=6,
)


@pytest.mark.timeout(170)
@settings(max_examples=N_CHECK, deadline=None, derandomize=CI, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(["field", "gel-only", "discrete-element"]),
    edits=st.lists(
        st.tuples(
            st.sampled_from(
                [
                    "t",
                    "steps",
                    "rows",
                    "scene",
                    "kind",
                    "dt",
                    "newton",
                    "energy",
                    "snaps",
                    "header",
                    "ranks",
                    "new",
                ]
            ),
            st.one_of(JSONISH, st.just(float("nan")), st.just(-5.0), st.just(1e300)),
        ),
        min_size=1,
        max_size=3,
    ),
    drop=st.lists(st.sampled_from(["x", "w", "chem_c", "state_v", "snap0_x", "meta"]), max_size=2),
)
def test_fuzz_edited_checkpoints(kind, edits, drop):
    """A checkpoint's meta edited (any JSON value at any key) or its arrays dropped: --resume's
    check passes it whole or refuses it with SceneError, never another exception; what
    passes holds a time in [0, end] and one numeric row per step (issue 38 item 6)."""
    import math as m

    from gelfem import checkpoints

    s, saved = _valid_checkpoint(kind)
    for key, value in edits:
        saved.meta[key] = value
    for name in drop:
        saved.arrays.pop(name, None)
    try:
        checkpoints.verify(saved, s)
    except scn.SceneError as err:
        hypothesis.event(f"refused: {str(err).split(': ', 2)[-1][:30]}")
        return
    t = saved.meta["t"]
    assert m.isfinite(t) and 0 <= t <= s.time.end
    assert len(saved.meta["rows"]) == saved.meta["steps"] + 1
