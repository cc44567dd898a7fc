"""Fuzz the public API with valid and hostile arguments and count what comes back.

Every case calls one public entry point with arguments drawn from per-kind pools (valid values,
and hostile ones: NaN, inf, complex, bool, strings, None, wrong shapes, huge and tiny
numbers, wrong mode strings, malformed JSON and TOML).  Outcomes:

* ``ok``                 returned; for valid input every returned number is finite
* ``named_error``        ValueError/TypeError whose one-line message names an argument
* ``unnamed_error``      ValueError/TypeError naming no argument (or a multi-line message)
* ``other_exception``    any other exception (RecursionError, KeyError, OverflowError, ...)
* ``silent_nonfinite``   valid input, but a NaN/inf in the result
* ``rejected_valid``     valid input refused (reported, not a failure by itself)
* ``accepted_invalid``   hostile input returned a value (reported: e.g. a 1-D state batch)

Usage: ``python tools/fuzz_api.py [--cases 10000] [--seed 0]``; exit status 1 if any
unnamed error, other exception or silent non-finite result was seen.
"""

from __future__ import annotations

import argparse
import collections
import importlib.util
import json
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("gbmpc") is None:  # run from a checkout without installing
    sys.path.insert(0, str(ROOT / "src"))

from gbmpc import cost, transition  # noqa: E402
from gbmpc.gait import Gait, GaitDesign  # noqa: E402
from gbmpc.graph import GraphSpec  # noqa: E402
from gbmpc.model import Biped, BipedParams, mirror  # noqa: E402

BAD = "bad"
SLOW_TEXT = (ROOT / "gaits" / "slow.json").read_text()


# --------------------------------------------------------------------------- value pools
def _hostile_scalars():
    return [
        0,
        -1.0,
        0.0,
        1e-300,
        -1e-300,
        1e300,
        -1e308,
        math.nan,
        math.inf,
        -math.inf,
        True,
        "0.5",
        "abc",
        None,
        0.5j,
        1 + 0j,
        [0.5, 0.5],
        np.array([[0.5]]),
        b"x",
        {},
        2**70,
    ]


def state(rng, n=10, valid=None):
    """(value, is_valid) for a state-like vector of length n."""
    if valid is None:
        valid = rng.random() < 0.5
    if valid:
        q = rng.uniform(-1.0, 1.0, n)
        if n == 10:
            q[5:] = rng.uniform(-3.0, 3.0, 5)
        return q, True
    pool = [
        np.full(n, np.nan),
        np.r_[np.zeros(n - 1), np.inf],
        np.zeros(n) + 1j,
        np.zeros(n - 1),
        np.zeros(n + 1),
        np.zeros((2, 3, n)),
        "abc",
        None,
        ["a"] * n,
        np.ones(n, dtype=bool),
        np.full(n, 1e300),
        np.zeros(0),
        [1.0] * (n - 1) + ["x"],
        [1.0] * (n - 1) + [None],
        np.zeros(n, dtype=object),
        np.full(n, 1e7),
        math.nan,
        0.5,
        {},
    ]
    return pool[rng.integers(len(pool))], False


def scalar(rng, lo, hi, valid=None):
    if valid is None:
        valid = rng.random() < 0.5
    if valid:
        return float(rng.uniform(lo, hi)), True
    pool = _hostile_scalars()
    return pool[rng.integers(len(pool))], False


def mode(rng, valid=None, pool=("L", "R")):
    if valid is None:
        valid = rng.random() < 0.6
    if valid:
        return pool[rng.integers(len(pool))], True
    bad = [0, 1, b"L", "X", None, ["L"], "", "l", "LR", 1.0, np.array("L"), np.str_("Q")]
    return bad[rng.integers(len(bad))], False


def times(rng, h, valid=None):
    if valid is None:
        valid = rng.random() < 0.6
    if valid:
        hh = h if isinstance(h, float) and math.isfinite(h) and 0 < h < 10 else 0.5
        return (np.linspace(0, hh, int(rng.integers(1, 6))) if rng.random() < 0.5 else hh / 2), True
    pool = [math.nan, "x", 0.5j, np.array([[[0.1]]]), None, np.inf, 1e300]
    return pool[rng.integers(len(pool))], False


# --------------------------------------------------------------------------- targets
BIPED = Biped()


def _gait_text(rng):
    """(text, valid): the shipped slow gait, possibly with one field broken."""
    d = json.loads(SLOW_TEXT)
    r = rng.integers(16)
    if r < 4:
        return SLOW_TEXT, True
    edits = {
        4: lambda: d.__setitem__("T1", math.nan),
        5: lambda: d.__setitem__("T1", d["T"] + 1.0),
        6: lambda: d.pop("T"),
        7: lambda: d["waypoints"].pop("c"),
        8: lambda: d["waypoints"]["a"].__setitem__("q", [1, 2]),
        9: lambda: d["waypoints"]["b"].__setitem__("mode", 0),
        10: lambda: d.__setitem__("gamma", "fast"),
        11: lambda: d.__setitem__("schema", "other"),
        12: lambda: d.__setitem__("kind", 5),
        13: lambda: d["waypoints"]["a"].__setitem__("qd", [1e400] * 5),
    }
    if r in edits:
        edits[r]()
        return json.dumps(d, allow_nan=True), False
    pool = ["[]", "{}", '{"schema":"gbmpc.gait/1"}', "[" * 100000, "nul", "", "1e999"]
    return pool[rng.integers(len(pool))], False


def _params_kwargs(rng):
    names = [f for f in BipedParams.__dataclass_fields__]
    kw, valid = {}, True
    for _ in range(int(rng.integers(1, 4))):
        k = names[rng.integers(len(names))]
        if rng.random() < 0.5:
            lo, hi = (0.1, 0.9) if k.startswith("c_") else (0.01, 50.0)
            kw[k] = float(rng.uniform(lo, hi))
        else:
            pool = _hostile_scalars() + [1e160, 1e5, -0.1]
            kw[k] = pool[rng.integers(len(pool))]
            valid = False
    return kw, valid


def _design_kwargs(rng):
    names = [f for f in GaitDesign.__dataclass_fields__]
    k = names[rng.integers(len(names))]
    pool = _hostile_scalars() + [1e9, 10**8, -5, 5.0, "no", (1.0, 2.0), (5.0, 5.0, 5.0)]
    return {k: pool[rng.integers(len(pool))]}, None  # validity not known: only errors counted


def _spec_dict(rng):
    d = {
        "motions": [{"name": "s", "gamma": 0.0, "stand_still": [0.0, 0.1, -0.1, 0.2, 0.0]}],
        "N": 10,
    }
    k = rng.integers(9)
    pool = _hostile_scalars() + [10**8, 1e8, -3]
    v = pool[rng.integers(len(pool))]
    if k == 0:
        return d, True
    if k == 1:
        d["N"] = v
    elif k == 2:
        d["motions"][0]["gamma"] = v
    elif k == 3:
        d["mu"] = v
    elif k == 4:
        d["motions"] = v
    elif k == 5:
        d["motions"][0]["stand_still"] = v
    elif k == 6:
        d["R"] = v
    elif k == 7:
        d["robot"] = {"m_body": v}
    else:
        d["stand_still_h"] = v
    return d, None


def case(rng):
    """(name, thunk, argnames, valid) for one random call."""
    k = int(rng.integers(17))
    x0, v0 = state(rng)
    x1, v1 = state(rng, valid=v0 if rng.random() < 0.7 else None)
    h, vh = scalar(rng, 0.05, 1.5, valid=(v0 and v1) if rng.random() < 0.7 else None)
    md, vm = mode(rng, valid=True if rng.random() < 0.7 else None)
    q, vq = state(rng, 5)
    qd, vqd = state(rng, 5, valid=vq if rng.random() < 0.7 else None)
    v, vv = state(rng, 5, valid=vq if rng.random() < 0.7 else None)
    if k == 0:
        t, vt = times(rng, h)
        return (
            "cubic",
            lambda: transition.cubic(x0, x1, h, t),
            ("x0", "x1", "h", "t"),
            (v0 and v1 and vh and vt),
        )
    if k == 1:
        return (
            "midpoint_cost",
            lambda: transition.midpoint_cost(BIPED, x0, x1, h, md),
            ("x0", "x1", "h", "mode"),
            v0 and v1 and vh and vm,
        )
    if k == 2:
        return (
            "exact_cost",
            lambda: transition.exact_cost(BIPED, x0, x1, h, md, nodes=4),
            ("x0", "x1", "h", "mode", "nodes"),
            v0 and v1 and vh and vm,
        )
    if k == 3:
        return (
            "hermite_coefficients",
            lambda: transition.hermite_coefficients(x0, x1, h),
            ("x0", "x1", "h"),
            v0 and v1 and vh,
        )
    if k == 4:
        return "mass_matrix", lambda: BIPED.mass_matrix(q, md), ("q", "mode"), vq and vm
    if k == 5:
        return "bias", lambda: BIPED.bias(q, qd, md), ("q", "qd", "mode"), vq and vqd and vm
    if k == 6:
        return (
            "inverse_dynamics",
            lambda: BIPED.inverse_dynamics(q, qd, v, md),
            ("q", "qd", "v", "mode"),
            vq and vqd and vv and vm,
        )
    if k == 7:
        u, vu = state(rng, 6)
        return (
            "forward_dynamics",
            lambda: BIPED.forward_dynamics(q, qd, u, md),
            ("q", "qd", "u", "mode"),
            vq and vqd and vu and vm,
        )
    if k == 8:
        return "ankle_positions", lambda: BIPED.ankle_positions(q), ("q",), vq
    if k == 9:
        return (
            "ground_reaction",
            lambda: BIPED.ground_reaction(q, qd, v, md),
            ("q", "qd", "qdd", "mode"),
            vq and vqd and vv and vm,
        )
    if k == 10:
        kind, vk = mode(rng, pool=("LR", "RL"))
        return (
            "impact",
            lambda: BIPED.impact(q, qd, kind),
            ("q", "qd_minus", "kind"),
            vq and vqd and vk,
        )
    if k == 11:
        return (
            "progress",
            lambda: cost.progress(BIPED, q, qd, md),
            ("q0", "q1", "mode"),
            vq and vqd and vm,
        )
    if k == 12:
        return "mirror", lambda: mirror(x0), ("x",), v0
    if k == 13:
        text, vt = _gait_text(rng)
        return "Gait.from_json_text", lambda: Gait.from_json_text(text), _GAIT_NAMES, vt
    if k == 14:
        kw, vp = _params_kwargs(rng)
        return "BipedParams", lambda: BipedParams(**kw).total_mass, tuple(kw), vp
    if k == 15:
        kw, vd = _design_kwargs(rng)
        return "GaitDesign", lambda: GaitDesign(**kw), tuple(kw), vd
    d, vs = _spec_dict(rng)
    return "GraphSpec.from_dict", lambda: GraphSpec.from_dict(d), _SPEC_NAMES, vs


_GAIT_NAMES = ("gait JSON", "schema", "T1", "T", "waypoints", "gamma", "kind", "JSON")
_SPEC_NAMES = ("GraphSpec", "N", "gamma", "mu", "motions", "stand_still", "R", "robot")


def _finite(obj) -> bool:
    if obj is None or isinstance(obj, str | bool):
        return True
    if isinstance(obj, tuple | list):
        return all(_finite(o) for o in obj)
    if isinstance(obj, dict):
        return all(_finite(o) for o in obj.values())
    if isinstance(obj, int | float | np.floating | np.integer | np.ndarray):
        a = np.asarray(obj)
        return a.dtype.kind not in "fc" or bool(np.all(np.isfinite(a)))
    if hasattr(obj, "__dataclass_fields__"):
        return all(_finite(getattr(obj, f)) for f in obj.__dataclass_fields__)
    return True


def classify(thunk, argnames, valid) -> tuple[str, str]:
    """(outcome, detail) of one call."""
    try:
        with warnings.catch_warnings():
            # a ComplexWarning (a silent cast to real) is an error; overflow warnings of the
            # validators' cheap |x|² test on 1e300 inputs are not (a named error follows)
            warnings.simplefilter("error", np.exceptions.ComplexWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            out = thunk()
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        named = "\n" not in msg and any(n in msg for n in argnames)
        if valid:
            return "rejected_valid", f"{type(exc).__name__}: {msg[:120]}"
        return ("named_error", "") if named else ("unnamed_error", f"{type(exc).__name__}: {msg}")
    except Exception as exc:  # noqa: BLE001 - the point is to count these
        return "other_exception", f"{type(exc).__name__}: {str(exc)[:120]}"
    if valid and not _finite(out):
        return "silent_nonfinite", ""
    if valid is False:
        return "accepted_invalid", _describe(thunk)
    return "ok", ""


def _describe(thunk) -> str:
    """The closure's argument values, shortened (for the accepted_invalid examples)."""
    vals = [
        c.cell_contents for c in (thunk.__closure__ or ()) if not isinstance(c.cell_contents, Biped)
    ]
    return "; ".join(repr(v)[:50].replace("\n", " ") for v in vals)


FAILURES = ("unnamed_error", "other_exception", "silent_nonfinite")


def run(n: int, seed: int = 0, verbose: bool = False) -> dict:
    rng = np.random.default_rng(seed)
    counts = collections.Counter()
    per = collections.defaultdict(collections.Counter)
    examples: dict[str, list[str]] = collections.defaultdict(list)
    for _ in range(n):
        name, thunk, argnames, valid = case(rng)
        outcome, detail = classify(thunk, argnames, valid)
        counts[outcome] += 1
        per[name][outcome] += 1
        if outcome in FAILURES + ("rejected_valid", "accepted_invalid") and detail:
            if len(examples[outcome]) < 12:
                examples[outcome].append(f"{name}: {detail}")
    return {
        "cases": n,
        "seed": seed,
        "counts": dict(counts),
        "per_target": per,
        "examples": dict(examples),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = run(args.cases, args.seed)
    dt = time.perf_counter() - t0
    print(f"{res['cases']} cases (seed {res['seed']}) in {dt:.1f} s")
    for k in ("ok", "named_error", "accepted_invalid", "rejected_valid") + FAILURES:
        print(f"  {k:18s} {res['counts'].get(k, 0)}")
    for k, ex in res["examples"].items():
        for e in ex:
            print(f"  e.g. {k}: {e}")
    print("per target:")
    for name, c in sorted(res["per_target"].items()):
        print(f"  {name:22s} " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
    return 1 if any(res["counts"].get(k, 0) for k in FAILURES) else 0


if __name__ == "__main__":
    sys.exit(main())
