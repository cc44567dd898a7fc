"""How benchmarks/bench_robustness.py merges a new run into an existing robustness.json.

A re-run of one section of one law must replace exactly that section; the other sections, the
other laws (with ``--merge-laws``) and the other plants stay; run times add up over the runs
that recorded one (runs merged by hand may lack them).
"""

from __future__ import annotations

import importlib.util
import json
import time
from argparse import Namespace
from pathlib import Path

import pytest

from gbmpc.analysis.robustness import SCHEMA, RobustnessConfig

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location(
        "bench_robustness", ROOT / "benchmarks" / "bench_robustness.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


OLD_PUSH = {"slow": {"50": {"fwd": 20.0, "back": 24.0}}}
NEW_PUSH = {"slow": {"50": {"fwd": 17.0, "back": 25.0}}}
RANDOM = {"5": {"mean_steps": 38.5}}


def _old_document() -> dict:
    return {
        "schema": SCHEMA,
        "headline_law": "mpc",
        "plants": {
            "sim": {
                "laws": {
                    "mpc": {
                        "push": OLD_PUSH,
                        "random": RANDOM,
                        "wall_time_s": {"push": 100.0, "random": 50.0},
                    },
                    "qp": {"push": OLD_PUSH, "wall_time_s": {"push": 90.0}},
                },
                "headline_grid_law": "mpc",
                "runs": [
                    {"started_utc": "a", "wall_time_s": 150.0, "cpu_time_s": 140.0},
                    {"started_utc": "b"},  # merged by hand: no times
                ],
            },
            "mujoco": {"laws": {"mpc": {"push": OLD_PUSH}}},
        },
    }


def _args(merge: bool) -> Namespace:
    return Namespace(
        plant="sim",
        merge_laws=merge,
        sections=["push"],
        config=ROOT / "configs" / "paper.toml",
        quick=False,
        headline="mpc",
        jobs=1,
    )


def _run(bench, tmp_path, merge: bool) -> dict:
    out = tmp_path / "robustness.json"
    out.write_text(json.dumps(_old_document()))
    results = {"mpc": {"push": NEW_PUSH, "wall_time_s": {"push": 30.0}}}
    return bench._document(
        out, _args(merge), RobustnessConfig(), ["mpc"], results, {}, "c", time.perf_counter(), 7.0
    )


def test_a_rerun_section_replaces_only_that_section_of_that_law(bench, tmp_path):
    doc = _run(bench, tmp_path, merge=True)
    sim = doc["plants"]["sim"]
    assert sim["laws"]["mpc"]["push"] == NEW_PUSH
    assert sim["laws"]["mpc"]["random"] == RANDOM  # not re-run: kept
    assert sim["laws"]["mpc"]["wall_time_s"] == {"push": 30.0, "random": 50.0}
    assert sim["laws"]["qp"]["push"] == OLD_PUSH  # another law: kept with --merge-laws
    assert doc["plants"]["mujoco"]["laws"]["mpc"]["push"] == OLD_PUSH  # another plant: kept
    assert [r["started_utc"] for r in sim["runs"]] == ["a", "b", "c"]
    assert sim["wall_time_s"] == pytest.approx(150.0 + sim["runs"][-1]["wall_time_s"])
    assert sim["cpu_time_s"] == pytest.approx(147.0)
    assert doc["headline_law"] == "mpc" and doc["schema"] == SCHEMA


def test_without_merge_laws_the_plant_holds_only_the_new_run(bench, tmp_path):
    doc = _run(bench, tmp_path, merge=False)
    sim = doc["plants"]["sim"]
    assert set(sim["laws"]) == {"mpc"}
    assert sim["laws"]["mpc"] == {"push": NEW_PUSH, "wall_time_s": {"push": 30.0}}
    assert [r["started_utc"] for r in sim["runs"]] == ["c"]
    assert doc["plants"]["mujoco"]["laws"]["mpc"]["push"] == OLD_PUSH


def test_the_document_is_written_atomically_and_only_at_the_given_path(bench, tmp_path):
    out = tmp_path / "sub" / "r.json"
    bench._write_atomic(out, {"schema": SCHEMA})
    assert json.loads(out.read_text()) == {"schema": SCHEMA}
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["r.json", "sub"]
    with pytest.raises(ValueError, match="Out of range float"):
        bench._write_atomic(out, {"x": float("nan")})
    assert json.loads(out.read_text()) == {"schema": SCHEMA}  # the old file is intact
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["r.json", "sub"]
