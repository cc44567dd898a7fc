"""Hypothesis fuzz of the public API and the CLI (issue 13): a few thousand cases, seconds.

Properties: a hostile argument gives only a ValueError/TypeError whose one-line message names
the argument; valid input never gives NaN/inf.  The CLI turns any config into exit status 0 or
2 with one line on stderr, never a traceback.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gbmpc import cli, transition
from gbmpc.gait import Gait
from gbmpc.model import Biped

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fuzz_api", ROOT / "tools" / "fuzz_api.py")
fuzz_api = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz_api)

BIPED = Biped()
# the validators' cheap |x|² test overflows (with a warning) on 1e300 before the named error
pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
FAST = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

finite = st.floats(-1.0, 1.0, allow_nan=False)
states = st.lists(finite, min_size=10, max_size=10).map(np.array)
times = st.floats(transition.H_MIN, 2.0, allow_nan=False)
hostile = st.sampled_from(
    [math.nan, math.inf, 1e-300, 0.0, -1.0, 1e300, 0.5j, "0.5", None, True, [[0.5]], b"L"]
)
hostile_states = st.sampled_from(
    [
        np.full(10, np.nan),
        np.zeros(10) + 1j,
        np.zeros(9),
        "abc",
        None,
        np.ones(10, dtype=bool),
        np.full(10, 1e300),
        [0.0] * 9 + ["x"],
    ]
)
hostile_modes = st.sampled_from([0, 1, b"L", "X", None, "", "LR", 1.0, ["Q"]])


def assert_named(exc: BaseException, *names: str) -> None:
    assert isinstance(exc, ValueError | TypeError), repr(exc)
    msg = str(exc)
    assert "\n" not in msg and any(n in msg for n in names), msg


def finite_all(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a))) for a in arrays)


@FAST
@given(states, states, times, st.floats(0.0, 1.0))
def test_cubic_and_costs_finite_for_valid_input(x0, x1, h, s):
    q, qd, v = transition.cubic(x0, x1, h, s * h)
    assert finite_all(q, qd, v)
    for mode in ("L", "R"):
        assert math.isfinite(float(transition.midpoint_cost(BIPED, x0, x1, h, mode)))


@FAST
@given(states, states, hostile)
def test_cubic_hostile_h_named(x0, x1, h):
    with pytest.raises((ValueError, TypeError)) as ei:
        transition.cubic(x0, x1, h, 0.0)
    assert_named(ei.value, "h")


@FAST
@given(hostile_states, states, times)
def test_cubic_hostile_state_named(x0, x1, h):
    with pytest.raises((ValueError, TypeError)) as ei:
        transition.midpoint_cost(BIPED, x0, x1, h, "L")
    assert_named(ei.value, "x0")


@FAST
@given(states, times, hostile_modes)
def test_hostile_mode_named(x, h, mode):
    with pytest.raises((ValueError, TypeError)) as ei:
        transition.midpoint_cost(BIPED, x, x, h, mode)
    assert_named(ei.value, "mode")
    with pytest.raises((ValueError, TypeError)) as ei:
        BIPED.mass_matrix(x[:5], mode)
    assert_named(ei.value, "mode")


def test_issue_examples():
    x = np.zeros(10)
    with pytest.raises(ValueError, match="mode must be 'L', 'R'"):
        transition.midpoint_cost(BIPED, x, x, 0.5, 0)
    with pytest.raises(ValueError, match=r"h must be a transition time in \[1e-06, 1e\+06\] s"):
        transition.cubic(np.zeros(10), np.full(10, 0.1), 1e-300, 0.0)
    with pytest.raises(ValueError, match="x0 must be real, got a complex array"):
        transition.cubic(np.zeros(10) + 1j, x, 0.5, 0.0)
    with pytest.raises(ValueError, match=r"gait JSON: must be a JSON object"):
        Gait.from_json_text("[]")
    with pytest.raises(ValueError, match=r"\[\]: cannot read gait file"):
        Gait.from_json("[]")
    with pytest.raises(ValueError, match=r"gait JSON: gamma: missing"):
        Gait.from_json_text('{"schema":"gbmpc.gait/1"}')
    with pytest.raises(ValueError, match=r"l_thigh must be in \(0, 100\]"):
        Biped.__init__  # noqa: B018 - the class exists
        from gbmpc.model import BipedParams

        BipedParams(l_thigh=1e160)


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda d: d.__setitem__("T1", math.nan), "T1"),
        (lambda d: d.__setitem__("T1", d["T"] + 0.1), "T1"),
        (lambda d: d.pop("waypoints"), "waypoints"),
        (lambda d: d["waypoints"].pop("e"), "waypoints.e"),
        (lambda d: d["waypoints"]["a"].__setitem__("mode", "X"), "waypoints.a.mode"),
    ],
)
def test_gait_json_named_key(tmp_path, edit, key):
    import json

    d = json.loads((ROOT / "gaits" / "slow.json").read_text())
    edit(d)
    p = tmp_path / "g.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError) as ei:
        Gait.from_json(p)
    msg = str(ei.value)
    assert msg.startswith(f"{p}: ") and f"{key}" in msg, msg


@settings(max_examples=1, deadline=None)
@given(st.integers(0, 2**31))
def test_api_fuzz_harness_no_unnamed_errors(seed):
    res = fuzz_api.run(2000, seed=seed % 1000)
    bad = {k: res["counts"].get(k, 0) for k in fuzz_api.FAILURES}
    assert bad == dict.fromkeys(fuzz_api.FAILURES, 0), res["examples"]


# ------------------------------------------------------------------------ the CLI
toml_values = st.one_of(
    st.integers(-(2**40), 2**40),
    st.floats(allow_nan=False),
    st.text(max_size=5),
    st.booleans(),
    st.lists(st.floats(-10, 10), max_size=4),
)
gait_keys = st.sampled_from(
    ["gamma", "starts", "grid", "seed", "refine", "cop_margin", "torque_limit", "mu", "bogus"]
)


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(gait_keys, toml_values)
def test_cli_gait_config_never_tracebacks(tmp_path, capsys, monkeypatch, key, value):
    # the input handling is under test, not the optimiser: a valid design returns the shipped
    # gait at once
    import gbmpc.gait.optimize

    shipped = Gait.from_json(ROOT / "gaits" / "slow.json")

    def fake_optimize(biped, design, progress=None, **kw):
        shipped.gamma = design.gamma
        return shipped

    # gbmpc gait runs gbmpc.gait.motions.run_design, which looks the optimiser up there
    monkeypatch.setattr(gbmpc.gait.optimize, "optimize_gait", fake_optimize)
    cfg = tmp_path / "g.toml"
    # maxfev = 1, starts = 1 and no refinement keep a valid config to a fraction of a second
    base = {"gamma": 6000.0, "maxfev": 1, "starts": 1, "restarts": 0, "refine": False}
    base[key] = value
    cfg.write_text("[gait]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in base.items()))
    out = tmp_path / "o.json"
    code = cli.main(["gait", "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    errors = [ln for ln in err.replace("\r", "\n").splitlines() if ln.startswith("gbmpc:")]
    if code == 0:
        assert Gait.from_json(out).gamma == base["gamma"] and errors == []
    else:
        assert code == 2 and len(errors) == 1 and str(cfg) in errors[0], err
