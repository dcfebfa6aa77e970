"""Executables of the bags area: --help, bag info / analyze / repair on real files, bad input."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from b2p2_core.bag.synthetic import write_climb_bag

ROOT = Path(__file__).resolve().parents[2]


def _run(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.mark.parametrize("exe", ["recorder", "player", "bag"])
def test_help_exits_zero(exe: str):
    r = _run(f"b2p2_control.nodes.{exe}", "--help", timeout=30)
    assert r.returncode == 0 and "usage:" in r.stdout


def test_bag_cli_info_analyze_repair(tmp_path: Path):
    bag = tmp_path / "climb"
    write_climb_bag(bag)
    r = _run("b2p2_control.nodes.bag", "info", str(bag))
    assert r.returncode == 0 and "Messages:          3468" in r.stdout and "latched" in r.stdout
    info = json.loads(_run("b2p2_control.nodes.bag", "info", "--json", str(bag)).stdout)
    assert info["message_count"] == 3468 and info["torn_files"] == []
    r = _run("b2p2_control.nodes.bag", "analyze", str(bag), "-o", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    assert "steps climbed: 3" in r.stdout and r.stdout.count("\nMT") == 3
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert len(rep["mass_transfers"]) == 3
    assert (tmp_path / "out" / "inclination.png").exists() and (tmp_path / "out" / "cog_zmp.png").exists()
    # a torn copy: no summary, cut inside the last chunk (located by an independent reader)
    torn = tmp_path / "torn"
    shutil.copytree(bag, torn, ignore=shutil.ignore_patterns("analysis"))
    f = torn / "climb_0.mcap"
    with open(f, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    assert len(chunks) >= 2
    last = max(chunks, key=lambda c: c.chunk_start_offset)
    data = f.read_bytes()
    f.write_bytes(data[: last.chunk_start_offset + last.chunk_length // 2])
    r = _run("b2p2_control.nodes.bag", "info", str(torn))
    assert r.returncode == 0 and "Torn files:" in r.stdout
    r = _run("b2p2_control.nodes.bag", "repair", str(torn))
    assert r.returncode == 0 and "repaired:" in r.stdout
    info = json.loads(_run("b2p2_control.nodes.bag", "info", "--json", str(torn)).stdout)
    assert info["torn_files"] == [] and 0 < info["message_count"] < 3468


def test_bad_input_gives_clear_errors(tmp_path: Path):
    r = _run("b2p2_control.nodes.bag", "info", str(tmp_path / "nothing"))
    assert r.returncode == 1 and "no bag at" in r.stderr
    r = _run("b2p2_control.nodes.player", str(tmp_path / "nothing"))
    assert r.returncode == 2 and "player:" in r.stderr
    garbage = tmp_path / "g"
    garbage.mkdir()
    (garbage / "g_0.mcap").write_bytes(b"not an mcap file at all" * 10)
    r = _run("b2p2_control.nodes.bag", "repair", str(garbage))
    assert r.returncode == 0 and "0 messages recovered" in r.stdout
    (tmp_path / "exists").mkdir()
    (tmp_path / "exists" / "x").write_text("x")
    r = _run("b2p2_control.nodes.recorder", "-o", str(tmp_path / "exists"), timeout=30)
    assert r.returncode == 2 and "exists and is not empty" in r.stderr
