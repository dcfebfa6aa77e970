"""Ctrl-C (or a kill of the bringup itself) at any moment: every process stops, the bag is intact."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from ros_harness import Process, installed_executable, wait_for

pytest.importorskip("pybullet")


def _bringup(run_dir: Path) -> list[str]:
    exe = installed_executable("b2p2_control", "bringup")
    return [str(exe), "--mode", "sim", "--run-dir", str(run_dir), "--joystick", "no",
            "--set", "world=3x0.20x0.25", "--set", "steps=3"]


def _processes_of(run_dir: Path) -> list[int]:
    """PIDs of the run's processes: the bringup gives each B2P2_RUN_DIR=<run dir>."""
    key = f"B2P2_RUN_DIR={run_dir}".encode()
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if key in (d / "environ").read_bytes().split(b"\0"):
                    out.append(int(d.name))
            except OSError:
                pass
    return out


def _bag_messages(bag: Path) -> int:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return sum(1 for _ in reader.messages())


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "bringup-killed"])
def test_interrupt_stops_everything_and_keeps_the_bag(tmp_path, sig):
    run_dir = tmp_path / "run"
    proc = Process(_bringup(run_dir), log=tmp_path / "bringup.log")
    try:
        # Mid-run: the recorder is writing and the climb mission has started.
        mission = run_dir / "logs" / "climb_mission.log"
        wait_for(lambda: mission.exists() and "climber engaged" in mission.read_text(errors="replace"),
                 timeout=120, what="the climb to be under way (the recorder has been writing since start-up)")
        assert len(_processes_of(run_dir)) >= 8, "the system's processes are not all there"
        os.kill(proc.pid, sig)
        proc.proc.wait(timeout=40)
        wait_for(lambda: not _processes_of(run_dir), timeout=30,
                 what=f"every process of the run to exit (left: {_processes_of(run_dir)})")
    finally:
        proc.stop(timeout=25)
        for pid in _processes_of(run_dir):
            os.kill(pid, signal.SIGKILL)
    if sig == signal.SIGINT:
        assert proc.proc.returncode == 128 + signal.SIGINT, proc.output()[-2000:]
    # The recorder closed its bag (SIGINT from the bringup, or SIGTERM from the kernel when
    # the bringup died): complete, with metadata, read back by rosbags.
    assert (run_dir / "bag" / "metadata.yaml").is_file()
    assert _bag_messages(run_dir / "bag") > 0
