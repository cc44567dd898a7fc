"""Bad input gets one clear line and nothing is lost (issue 13): CLI regression cases.

Each case runs ``gbmpc.cli.main(argv)`` in process and asserts the exit status, that stderr is
one line ``gbmpc: error: <file>: <key>: ...`` naming the file and the field, that the target
file is unchanged (or absent) and that no temporary file is left behind.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gbmpc import cli
from gbmpc.fileio import atomic_path, atomic_write_bytes, atomic_write_text
from gbmpc.graph import Graph
from gbmpc.graph import io as gio

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper.toml"
GAITS = ROOT / "gaits"


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str) -> str:
    """The one error line; every other stderr line must be a progress bar (tqdm)."""
    rows = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    lines = [ln for ln in rows if not ln.rstrip().endswith("/s]")]
    assert len(lines) == 1, err
    assert lines[0].startswith("gbmpc: error: "), err
    return lines[0]


def digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.startswith(".") or ".tmp" in p.name)


def paper_config(tmp_path: Path, **replace) -> Path:
    """configs/paper.toml with absolute gait paths and some lines replaced."""
    text = PAPER.read_text().replace('"../gaits/', f'"{GAITS}/')
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / "paper.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def good_graph(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    cfg = paper_config(d)
    out = d / "good.npz"
    assert cli.main(["build", "--config", str(cfg), "--out", str(out)]) == 0
    return out


# ------------------------------------------------------------------------ gait configs
GAIT_CASES = [
    ("", "gait", "missing"),
    ("[gait]\ngamma = 6000\nrefine = 'no'\n", "gait.refine", "true or false"),
    ("[gait]\ngamma = 6000\ncop_margin = 0.5\n", "gait.cop_margin", r"allowed: \[0, 0.149\]"),
    ("[gait]\ngamma = 6000\nstarts = 1e9\n", "gait.starts", "integer"),
    ("[gait]\ngamma = 6000\ngrid = 100000000\n", "gait.grid", "<= 4096"),
    ("[gait]\ngamma = 6000\nseed = -1\n", "gait.seed", ">= 0"),
    ("[gait]\ngamma = 6000\nseed = 'abc'\n", "gait.seed", "integer"),
    ("[gait]\ngamma = 6000\ntorque_limit = 5.0\n", "gait.torque_limit", "3 limits"),
    ("[gait]\ngamma = 6000\ngait = 5\n", "gait", "unknown key"),
    ("[gait]\ngamma = 1e308\n", "gait.gamma", r"<= 1e\+06"),
    ("[gait\ngamma = 6000\n", "", "malformed TOML"),
    ("[gait]\ngamma = 6000\n[robot]\nm_body = -1.0\n", "robot", "m_body"),
    ("[gait]\ngamma = 6000\n[robot]\nlegs = 3\n", "robot", "unknown key"),
    ("[gait]\ngamma = 6000\n[robot]\nl_thigh = 1e160\n", "robot", "l_thigh"),
    ("[gait]\ngamma = 6000\nextra = 1\n", "gait", "unknown key"),
]


@pytest.mark.parametrize("text, key, problem", GAIT_CASES)
def test_bad_gait_config_one_line_exit_2_nothing_written(tmp_path, capsys, text, key, problem):
    cfg = tmp_path / "g.toml"
    cfg.write_text(text)
    out = tmp_path / "old.json"
    out.write_text("old contents\n")
    before = digest(out)
    code, _, err = run(["gait", "--config", cfg, "--out", out], capsys)
    line = one_error_line(err)
    assert code == 2
    assert f"{cfg}: " in line
    if key:
        assert f": {key}: " in line
    assert __import__("re").search(problem, line), line
    assert digest(out) == before
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize(
    "argv_tail, expect",
    [
        (["--seed", "abc"], "--seed"),
        (["--seed", "-1"], "--seed"),
        (["--gamma", "1e308"], "--gamma"),
        (["--gamma", "nan"], "--gamma"),
        (["--profile", "fancy"], "--profile"),
    ],
)
def test_bad_gait_options_one_line(tmp_path, capsys, argv_tail, expect):
    out = tmp_path / "g.json"
    code, _, err = run(["gait", "--out", out, *argv_tail], capsys)
    assert code == 2
    assert expect in one_error_line(err)
    assert not out.exists()


@pytest.mark.parametrize("kind", ["missing", "directory"])
def test_missing_or_directory_config(tmp_path, capsys, kind):
    cfg = tmp_path / "none.toml" if kind == "missing" else tmp_path
    code, _, err = run(["gait", "--config", cfg, "--out", tmp_path / "o.json"], capsys)
    line = one_error_line(err)
    assert code == 2 and str(cfg) in line
    assert ("No such file" if kind == "missing" else "directory") in line


@pytest.mark.parametrize("target", ["/dev/null", "dir"])
def test_non_regular_output_refused(tmp_path, capsys, target):
    out = tmp_path if target == "dir" else Path(target)
    code, _, err = run(["gait", "--out", out, "--gamma", "10"], capsys)
    assert code == 2
    assert "not a regular file" in one_error_line(err) or "directory" in err
    assert os.path.exists("/dev/null") and not Path("/dev/null").is_file()


# ------------------------------------------------------------------------ graph configs
GRAPH_CASES = [
    ({"N = 100": "N = 100000000"}, "N", "<= 10000"),
    ({"N = 100": "N = 1e8"}, "N", "integer"),
    ({"gamma = 12000.0": "gamma = 1e308"}, r"motions[2].gamma", r"<= 1e\+06"),
    ({"mu = 0.8": "mu = 'high'"}, "mu", "real number"),
    ({"mu = 0.8": "mu = 0.8\nfoo = 1"}, "", "unknown key"),
    ({'gait = "': 'gait = 5\nx = "'}, r"motions[0]", "unknown"),
    ({"stand_still_h = 0.5": "stand_still_h = 0.5\nrobot = {gravity = 0.0}"}, "", "gravity"),
]


@pytest.mark.parametrize("repl, key, problem", GRAPH_CASES)
def test_bad_graph_config_keeps_good_graph(tmp_path, capsys, good_graph, repl, key, problem):
    cfg = paper_config(tmp_path, **repl)
    out = tmp_path / "g.npz"
    out.write_bytes(good_graph.read_bytes())
    before = digest(out)
    code, _, err = run(["build", "--config", cfg, "--out", out], capsys)
    line = one_error_line(err)
    assert code == 2
    assert str(cfg) in line
    if key:
        assert f": {key}: " in line, line
    assert __import__("re").search(problem, line), line
    assert digest(out) == before
    assert leftovers(tmp_path) == []


def test_gait_gamma_must_agree_with_graph_config(tmp_path, capsys):
    cfg = paper_config(tmp_path, **{"gamma = 12000.0": "gamma = 9000.0"})
    code, _, err = run(["build", "--config", cfg, "--out", tmp_path / "g.npz"], capsys)
    line = one_error_line(err)
    assert code == 2
    assert "fast.json" in line and "12000" in line and "9000" in line
    assert not (tmp_path / "g.npz").exists()


def test_build_failing_checks_never_replaces_a_good_graph(tmp_path, capsys, good_graph):
    cfg = paper_config(tmp_path, **{"N = 100": "N = 1"})  # N = 1: switches impossible
    out = tmp_path / "g.npz"
    out.write_bytes(good_graph.read_bytes())
    before = digest(out)
    code, _, err = run(["build", "--config", cfg, "--out", out], capsys)
    assert code == 1 and "not written" in one_error_line(err)
    assert digest(out) == before
    code, _, err = run(["build", "--config", cfg, "--out", out, "--force"], capsys)
    assert code == 2 and "passes its checks" in one_error_line(err)
    assert digest(out) == before
    other = tmp_path / "failed.npz"
    code, _, _ = run(["build", "--config", cfg, "--out", other, "--force"], capsys)
    assert code == 1 and other.exists()
    assert leftovers(tmp_path) == []


def test_graph_records_its_sources(good_graph):
    g = Graph.load(good_graph)
    assert set(g.sources["gaits"]) == {"slow", "fast", "stand"}
    assert g.sources["gaits"]["slow"]["sha256"] == digest(GAITS / "slow.json")
    assert g.stale_sources() == []


# ------------------------------------------------------------------------ tampered graphs
def reseal(src: Path, dst: Path, edit) -> None:
    """Rewrite a graph with ``edit(arrays, meta)`` applied and a valid hash and seal."""
    raw = gio._unseal(src.read_bytes(), src)
    with np.load(io.BytesIO(raw), allow_pickle=False) as z:
        data = {k: np.array(z[k]) for k in z.files}
    meta = json.loads(str(data.pop("__meta__")[()]))
    meta.pop("sha256")
    edit(data, meta)
    meta["sha256"] = gio._content_hash(data, meta)
    buf = io.BytesIO()
    np.savez_compressed(buf, **data, __meta__=np.array(json.dumps(meta, sort_keys=True)))
    dst.write_bytes(gio._seal(buf.getvalue()))


def _nan_cost_to_go(data, meta):
    data["subgraph.1.cost_to_go"][3] = np.nan


def _cop_max(data, meta):
    i = int(np.flatnonzero(~data["edges.is_impact"])[0])
    data["edges.cop_max"][i] += 0.05


def _first_edge(data, meta):
    data["subgraph.0.first_edge"][0] = len(data["edges.src"]) - 1


def _gamma(data, meta):
    meta["subgraphs"][1]["gamma"] = (7000.0).hex()


@pytest.mark.parametrize(
    "edit, words",
    [
        (_nan_cost_to_go, "cost_to_go"),
        (_cop_max, "edges.cop_max"),
        (_first_edge, "first_edge"),
        (_gamma, "gamma"),
    ],
)
def test_sealed_but_invalid_graph_refused(tmp_path, capsys, good_graph, edit, words):
    bad = tmp_path / "bad.npz"
    reseal(good_graph, bad, edit)
    code, _, err = run(["inspect", bad], capsys)
    line = one_error_line(err)
    assert code == 2 and str(bad) in line and words in line, line


def test_untampered_reseal_loads(tmp_path, good_graph):
    same = tmp_path / "same.npz"
    reseal(good_graph, same, lambda d, m: None)
    assert Graph.load(same) == Graph.load(good_graph)


def test_inspect_missing_and_directory(tmp_path, capsys):
    for p in (tmp_path / "none.npz", tmp_path):
        code, _, err = run(["inspect", p], capsys)
        assert code == 2 and str(p) in one_error_line(err)


# ------------------------------------------------------------------------ the demo's graph
def test_demo_graph_stale_explicit_is_refused_cache_is_rebuilt(tmp_path, capsys):
    d = tmp_path / "cfg"
    d.mkdir()
    gaits = tmp_path / "gaits"
    gaits.mkdir()
    for n in ("slow", "fast", "stand"):
        (gaits / f"{n}.json").write_bytes((GAITS / f"{n}.json").read_bytes())
    cfg = d / "paper.toml"
    cfg.write_text(PAPER.read_text().replace('"../gaits/', f'"{gaits}/'))
    path = tmp_path / "g.npz"
    graph = cli._paper_graph(path, cfg, explicit=False)
    assert path.exists() and graph.stale_sources(cfg) == []
    before = digest(path)
    # the gait file changes (same γ, a tiny change in T): stale
    doc = json.loads((gaits / "slow.json").read_text())
    doc["T"] = doc["T"] + 1e-6
    (gaits / "slow.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"g\.npz: stale: .*slow\.json"):
        cli._paper_graph(path, cfg, explicit=True)
    assert digest(path) == before
    g2 = cli._paper_graph(path, cfg, explicit=False)
    assert digest(path) != before and g2.stale_sources(cfg) == []


def test_demo_header_names_the_loaded_graph(good_graph):
    g = Graph.load(good_graph)
    assert cli._graph_header(g) == "(stand γ = 0, slow γ = 6000, fast γ = 12000; N = 100)"


def test_shipped_file_does_not_use_the_current_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.shipped_file("configs/paper.toml") == PAPER
    with pytest.raises(ValueError, match="configs/none.toml"):
        cli.shipped_file("configs/none.toml")


# ------------------------------------------------------------------------ exit statuses
def test_ctrl_c_exits_130(monkeypatch, capsys):
    def boom(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_cmd_info", boom)
    code, _, err = run(["info"], capsys)
    assert code == 130 and "interrupted" in err


def test_internal_error_one_line_traceback_only_with_debug(monkeypatch, capsys):
    def boom(args):
        raise ZeroDivisionError("bug")

    monkeypatch.setattr(cli, "_cmd_info", boom)
    code, _, err = run(["info"], capsys)
    assert code == 1 and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gbmpc: internal error: ZeroDivisionError")
    code, _, err = run(["--debug", "info"], capsys)
    assert code == 1 and "Traceback" in err


def test_cli_entry_point_exit_status(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "gbmpc.cli", "inspect", str(tmp_path / "x.npz")],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
        check=False,
    )
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "x.npz" in r.stderr


# ------------------------------------------------------------------------ atomic writes
def test_atomic_write_keeps_old_file_on_write_failure(tmp_path):
    target = tmp_path / "gait.json"
    target.write_text("the old gait\n")
    code = (
        "import resource, signal, sys\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
        "from gbmpc.fileio import atomic_write_text\n"
        f"atomic_write_text({str(target)!r}, 'x' * 100000)\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
        check=False,
    )
    assert r.returncode != 0 and "File too large" in r.stderr
    assert target.read_text() == "the old gait\n"
    assert leftovers(tmp_path) == []
    assert resource.getrlimit(resource.RLIMIT_FSIZE)  # the limit was only in the child


def test_atomic_path_removes_temp_on_keyboard_interrupt(tmp_path):
    target = tmp_path / "fig.png"
    target.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise KeyboardInterrupt
    assert target.read_bytes() == b"old" and leftovers(tmp_path) == []


def test_atomic_write_replaces_and_keeps_mode(tmp_path):
    target = tmp_path / "s.json"
    target.write_text("a")
    target.chmod(0o640)
    atomic_write_text(target, "b")
    assert target.read_text() == "b" and (target.stat().st_mode & 0o777) == 0o640
    new = atomic_write_bytes(tmp_path / "n.bin", b"\0\1")
    assert new.read_bytes() == b"\0\1" and leftovers(tmp_path) == []


def test_graph_save_into_directory_leaves_nothing(tmp_path, good_graph):
    g = Graph.load(good_graph)
    d = tmp_path / "adir"
    d.mkdir()
    with pytest.raises(ValueError, match="adir: graph file path is a directory"):
        g.save(d)
    assert list(d.iterdir()) == [] and leftovers(tmp_path) == []


def test_cache_file_verified_by_recorded_digest(tmp_path):
    from gbmpc.fileio import cache_file_ok, record_cache_digest

    lib = tmp_path / "nmpc_x.so"
    lib.write_bytes(b"\x7fELF compiled")
    assert not cache_file_ok(lib)  # no digest recorded: not trusted
    record_cache_digest(lib)
    assert cache_file_ok(lib)
    lib.write_bytes(b"\x7fELF tampered")
    assert not cache_file_ok(lib)
    record_cache_digest(lib)
    lib.chmod(0o666)
    assert not cache_file_ok(lib)  # writable by others: not loaded
    assert not cache_file_ok(tmp_path / "missing.so")


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("profile", "paper", ["profile", "'paper'", "'physical'"]),
        ("robot", {"m_body": 22.0}, ["robot.m_body", "22.0", "20.0"]),
    ],
)
def test_gait_profile_and_robot_must_agree(tmp_path, capsys, field, value, words):
    d = json.loads((GAITS / "slow.json").read_text())
    if field == "robot":
        from gbmpc.model import BipedParams

        value = {**BipedParams().to_dict(), **value}
    d[field] = value
    (tmp_path / "slow.json").write_text(json.dumps(d))
    cfg = paper_config(tmp_path, **{f'"{GAITS}/slow.json"': f'"{tmp_path}/slow.json"'})
    code, _, err = run(["build", "--config", cfg, "--out", tmp_path / "g.npz"], capsys)
    line = one_error_line(err)
    assert code == 2 and all(w in line for w in words), line
    assert not (tmp_path / "g.npz").exists()


def test_demo_refuses_a_stale_explicit_graph_before_running(tmp_path, capsys, good_graph):
    cfg = paper_config(tmp_path)  # same content as the good graph's config, other file
    g = tmp_path / "g.npz"
    g.write_bytes(good_graph.read_bytes())
    before = digest(g)
    cfg.write_text(cfg.read_text() + "\n# edited\n")
    out = tmp_path / "out"
    code, _, err = run(["demo", "--graph", g, "--config", cfg, "--out", out], capsys)
    line = one_error_line(err)
    assert code == 2 and f"{g}: stale" in line and "config" in line
    assert digest(g) == before and not (out / "summary.json").exists()
