"""Config files: one schema per file kind, every message naming the file and the key.

File kinds
----------
gait TOML (``configs/gait_*.toml``)
    A ``[gait]`` table with the fields of :class:`gbmpc.gait.GaitDesign` (``gamma`` required)
    and an optional ``[robot]`` table.
graph TOML (``configs/paper.toml``)
    The fields of :class:`gbmpc.graph.GraphSpec` at top level (``motions`` required), an
    optional ``[robot]`` table.
``[robot]`` table
    Any field of :class:`gbmpc.model.BipedParams` (masses ``m_*`` [kg], lengths ``l_*`` [m],
    CoM fractions ``c_*``, inertias ``I_*`` [kg m²], ``foot_toe``, ``foot_heel``,
    ``ankle_height`` [m], ``gravity`` [m/s²]); missing keys default to Table I.

Limits (stated so that no config can take unbounded memory or time): file size ≤ 1 MB;
gait: ``starts`` ≤ 1000, ``restarts`` ≤ 100, ``maxfev`` ≤ 10⁶, ``grid`` ∈ [4, 4096],
``seed`` ∈ [0, 2³²−1], 0 ≤ γ ≤ 10⁶; graph: ``N`` ≤ 10000, ≤ 100 motions, ≤ 10000 extra
waypoints, ``samples``/``margin_samples`` ≤ 1000, ``exact_nodes`` ≤ 64 (see
:data:`gbmpc.graph.io.SPEC_LIMITS`).

Every loader raises :class:`gbmpc.validation.InputError` (a ValueError):
``"<file>: <key>: <problem> (allowed: ...)"``.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from gbmpc.fileio import MAX_CONFIG_BYTES, read_toml
from gbmpc.validation import as_input_error, check_keys

__all__ = [
    "MAX_CONFIG_BYTES",
    "read_toml",
    "robot_params",
    "load_gait_config",
    "load_graph_config",
    "as_input_error",
]


def robot_params(table, where="[robot]"):
    """BipedParams from a ``[robot]`` table (missing keys: Table I), or Table I for None."""
    from gbmpc.model import BipedParams

    if table is None:
        return BipedParams()
    known = tuple(f.name for f in fields(BipedParams))
    d = check_keys(table, where, known, table="robot")
    try:
        return BipedParams(**d)
    except (TypeError, ValueError) as exc:
        raise as_input_error(exc, where, "robot") from exc


def load_gait_config(path):
    """Read a gait TOML: ``(GaitDesign, BipedParams)``.

    Schema: top-level tables ``[gait]`` (required, ``gamma`` required), ``[robot]``
    (optional) and ``[start]`` (optional: ``warm_start``, ``include_guess``, ``found_by``,
    read by :func:`gbmpc.gait.design.read_config`); every other top-level key is refused.
    """
    from gbmpc.gait import GaitDesign
    from gbmpc.gait.design import read_config

    where = Path(path)
    d = read_toml(where, "gait config")
    check_keys(d, where, ("gait", "robot", "start"), ("gait",))
    if "start" in d:
        check_keys(d["start"], where, ("warm_start", "include_guess", "found_by"), table="start")
        try:
            read_config(where)  # warm-start paths exist, types
        except (TypeError, ValueError) as exc:
            raise as_input_error(exc, where, "start") from exc
    g = d["gait"]
    known = tuple(f.name for f in fields(GaitDesign))
    check_keys(g, where, known, ("gamma",), table="gait")
    params = robot_params(d.get("robot"), where)
    try:
        design = GaitDesign.from_dict(g)
        design.check_robot(params)
    except (TypeError, ValueError) as exc:
        raise as_input_error(exc, where, "gait") from exc
    return design, params


def load_graph_config(path):
    """Read a graph TOML: ``GraphSpec`` (its ``robot`` field holds the ``[robot]`` table)."""
    from gbmpc.graph import GraphSpec

    where = Path(path)
    d = read_toml(where, "graph config")
    known = tuple(f.name for f in fields(GraphSpec) if f.name != "base_dir")
    check_keys(d, where, known, ("motions",))
    if "robot" in d:
        robot_params(d["robot"], where)  # named errors for the [robot] table
    try:
        return GraphSpec.from_dict(d, base_dir=where.parent)
    except (TypeError, ValueError) as exc:
        raise as_input_error(exc, where) from exc
