"""MotorBus: every board's cycle in one thread, over real pseudo-terminals."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols.motor_bus import MotorBus
from b2p2_core.protocols.motor_link import JointCommand, MotorChannel

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "ros"))
from drivers_fakes import MotorBoardSim, PtyDevice  # noqa: E402

NAMES = ("left_track_joint", "right_track_joint", "front_joint")


def _boards(tmp_path: Path) -> list[MotorBoardSim]:
    boards = [MotorBoardSim(PtyDevice(tmp_path / n), n) for n in NAMES]
    for b in boards:
        b.start()
    return boards


def _stop(boards: list[MotorBoardSim], channels: list[MotorChannel]) -> None:
    for c in channels:
        c.close()
    for b in boards:
        b.stop()
        b.dev.close()


def test_boards_cycle_together_and_a_silent_one_delays_only_itself(tmp_path):
    boards = _boards(tmp_path)
    # reply timeout 0.5 s: a board served at once never comes near it, even on a loaded machine
    channels = [MotorChannel(n, b.path, reply_timeout=0.5, retries=2, check_identity=True)
                for n, b in zip(NAMES, boards)]
    ended: list[int] = []
    bus = MotorBus(channels, time.monotonic, ended.append)
    try:
        cmd = JointCommand(mb.MODE_VELOCITY, 0.01)
        # first cycles: initialisation (ATI, AT+WDT, AT+CLR) then the set-point, every board at once
        for i in range(3):
            bus.start(i, cmd)
        bus.serve(time.monotonic() + 2.0, done=range(3))
        assert sorted(ended) == [0, 1, 2]
        assert all(c.fb.connected for c in channels), [c.fb.last_error for c in channels]
        assert boards[0].board.state.setpoint == channels[0].to_counts(0.01)

        # the third board goes silent: its cycle lasts its retries (3 x 0.5 s); meanwhile the
        # other two complete cycle after cycle (one thread per board did that; a bus that
        # served the boards in turn would not)
        boards[2].mute.set()
        ended.clear()
        bus.start(2, cmd)
        deadline = time.monotonic() + 10.0
        while not bus.idle(2) and time.monotonic() < deadline:
            started = [i for i in (0, 1) if bus.idle(i)]
            for i in started:
                bus.start(i, cmd)
            bus.serve(time.monotonic() + 2.0, done=started)
        assert ended.count(2) == 1 and channels[2].client.stats.timeouts == 3
        assert channels[2].consecutive_failures == 1
        assert ended.count(0) >= 3 and ended.count(1) >= 3, ended
        assert channels[0].fb.connected and channels[1].fb.connected
    finally:
        bus.close()
        _stop(boards, channels)


def test_wake_ends_serve_at_once_from_another_thread(tmp_path):
    import threading

    bus = MotorBus([], time.monotonic)
    try:
        woke = threading.Timer(0.05, bus.wake)
        t0 = time.monotonic()
        woke.start()
        bus.serve(t0 + 5.0)
        assert time.monotonic() - t0 < 2.0
        woke.join()
    finally:
        bus.close()


def test_a_cycle_that_cannot_start_ends_at_once(tmp_path):
    ch = MotorChannel("front_joint", str(tmp_path / "absent"), reconnect_period=10.0)
    ended: list[int] = []
    bus = MotorBus([ch], time.monotonic, ended.append)
    try:
        bus.start(0, JointCommand(mb.MODE_HOLD))
        assert ended == [0] and bus.idle(0) and not ch.fb.connected
    finally:
        bus.close()
        ch.close()
