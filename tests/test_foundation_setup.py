"""tools/setup_env.sh: clear messages for missing prerequisites, and a fast warm run."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "tools" / "setup_env.sh"


def _bin_dir_without(tmp_path: Path, missing: str) -> Path:
    """A PATH directory holding links to the basic tools, but not ``missing``."""
    d = tmp_path / "bin"
    d.mkdir()
    for tool in ("bash", "env", "cat", "sha256sum", "cut", "mkdir", "touch", "find", "flock", "dirname",
                 "python3", "cmake", "cc", "c++", "gcc", "g++", "ls", "tail", "mv", "rm"):
        if tool == missing:
            continue
        found = shutil.which(tool)
        if found:
            (d / tool).symlink_to(found)
    return d


def _run(tmp_path: Path, env_extra: dict[str, str], path: Path) -> subprocess.CompletedProcess:
    env = {"HOME": str(tmp_path), "PATH": str(path), "B2P2_VENV": str(tmp_path / "venv"), **env_extra}
    return subprocess.run(["bash", str(SETUP)], env=env, capture_output=True, text=True, timeout=60)


def test_missing_cmake_is_a_clear_error(tmp_path):
    proc = _run(tmp_path, {"B2P2_PYTHON": sys.executable}, _bin_dir_without(tmp_path, "cmake"))
    assert proc.returncode != 0
    assert "cmake not found" in proc.stderr and "Traceback" not in proc.stderr


def test_unsupported_python_is_a_clear_error(tmp_path):
    fake = tmp_path / "python3.9"
    fake.write_text("#!/bin/sh\necho 3.9\n")
    fake.chmod(0o755)
    proc = _run(tmp_path, {"B2P2_PYTHON": str(fake)}, _bin_dir_without(tmp_path, "none"))
    assert proc.returncode != 0
    assert "Python 3.9 is not supported" in proc.stderr


def test_warm_setup_takes_seconds():
    """The test session itself ran the set-up: a second run with nothing changed is quick."""
    if not (ROOT / ".venv").is_dir():
        pytest.skip("not run through ./b2p2 test")
    t0 = time.monotonic()
    proc = subprocess.run(["bash", str(SETUP)], capture_output=True, text=True, timeout=300,
                          env={k: v for k, v in os.environ.items() if k != "B2P2_FORCE_BUILD"})
    elapsed = time.monotonic() - t0
    assert proc.returncode == 0, proc.stderr
    assert "colcon build" not in proc.stderr, "nothing changed, yet the workspace was rebuilt"
    print(f"warm set-up: {elapsed:.2f} s")
