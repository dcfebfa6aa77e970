"""The simulator's serial devices: the sensor board and the four motor boards on ptys.

Each device is a pseudo-terminal: the simulator keeps the master side, a driver opens the
slave path (``/dev/pts/N``) with pyserial exactly as it would open ``/dev/ttyS3``. Stable
names: symlinks in ``run_dir`` (``sensor_board``, ``motor_left_track_joint``, ...) and a
``devices.yaml`` listing them, so the driver nodes can be pointed at
``<run_dir>/sensor_board`` before the simulator even starts. The slave side is kept
open by the simulator too, so a driver may close and reopen the device at will.

Wire protocols: :mod:`b2p2_core.protocols.sensor_board` (one frame every 10 ms of
simulated time) and :mod:`b2p2_core.protocols.motor_board_emulator` (the board emulator, fed with
what the driver writes, its replies written back). Set-points read from the emulated
boards are applied to the simulation's motors in SI units through
``DEFAULT_COUNTS_PER_UNIT``; encoders (drive-pulley belt travel for the tracks, θ, l) and
faults (FAULT_DERAILED when the tension monitor says so) are written into the boards.
"""

from __future__ import annotations

import errno
import fcntl
import os
import select
import struct
import termios
import tty
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from ..protocols import motor_board as mb
from ..protocols import sensor_board as sb
from ..protocols.motor_board_emulator import BoardState, MotorBoardEmulator

if TYPE_CHECKING:
    from .engine import Simulation
    from .sensors import SimSensors


class Pty:
    """One pseudo-terminal in raw mode; the simulator holds master and slave fds."""

    def __init__(self, link: Path | None = None) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        attrs = termios.tcgetattr(self.slave)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(self.slave, termios.TCSANOW, attrs)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.link = link
        if link is not None:
            link.parent.mkdir(parents=True, exist_ok=True)
            tmp = link.with_name(link.name + f".{os.getpid()}.tmp")
            if tmp.is_symlink() or tmp.exists():
                tmp.unlink()
            os.symlink(self.path, tmp)
            os.replace(tmp, link)
        self.bytes_out = 0
        self.bytes_in = 0
        self.dropped = 0

    def read(self) -> bytes:
        try:
            data = os.read(self.master, 4096)
        except BlockingIOError:
            return b""
        except OSError as exc:  # EIO: no slave open (cannot happen while we hold it)
            if exc.errno == errno.EIO:
                return b""
            raise
        self.bytes_in += len(data)
        return data

    def write(self, data: bytes) -> None:
        """Non-blocking write; bytes that do not fit (nobody reading) are dropped and counted."""
        try:
            n = os.write(self.master, data)
        except BlockingIOError:
            n = 0
        self.bytes_out += n
        if n < len(data):
            self.dropped += len(data) - n
            # Nobody reads: flush what is queued so a driver opening later gets fresh data.
            try:
                termios.tcflush(self.slave, termios.TCIFLUSH)
            except termios.error:
                pass

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.link is not None and self.link.is_symlink() and os.readlink(self.link) == self.path:
            try:
                self.link.unlink()
            except OSError:
                pass


@dataclass
class DeviceStats:
    sensor_frames: int = 0
    motor_commands: dict[str, int] = field(default_factory=dict)


class SimDevices:
    """Sensor board + motor boards of one simulation (call :meth:`poll` every sim step)."""

    def __init__(self, sim: Simulation, sensors: SimSensors, run_dir: str | os.PathLike[str] | None = None,
                 motor_boards: bool = True, sensor_board: bool = True, frame_period: float = 1.0 / sb.FRAME_RATE_HZ,
                 counts_per_unit: Mapping[str, float] | None = None) -> None:
        self.sim = sim
        self.sensors = sensors
        self.run_dir = Path(run_dir) if run_dir else None
        self.frame_period = frame_period
        self.k = dict(counts_per_unit or mb.DEFAULT_COUNTS_PER_UNIT)
        self.encoder = sb.SensorFrameEncoder()
        self._next_frame = 0.0
        self.stats = DeviceStats()
        self.sensor_pty = Pty(self._link("sensor_board")) if sensor_board else None
        self.boards: dict[str, tuple[Pty, MotorBoardEmulator]] = {}
        if motor_boards:
            for name in sim.motors:
                self.boards[name] = (Pty(self._link(f"motor_{name}")), MotorBoardEmulator(name, clock=lambda: sim.time))
        self._applied: dict[str, tuple[bool, int, int, int]] = {}
        self._masters = [pty.master for pty, _ in self.boards.values()]
        #: simulated time (s) at which each board last received a command from a driver
        self.last_command_time: dict[str, float] = {}
        if self.run_dir is not None:
            self.write_manifest()

    def _link(self, name: str) -> Path | None:
        return self.run_dir / name if self.run_dir is not None else None

    def paths(self) -> dict[str, str]:
        """Device paths (the /dev/pts names), by device name."""
        out: dict[str, str] = {}
        if self.sensor_pty:
            out["sensor_board"] = self.sensor_pty.path
        for name, (pty, _) in self.boards.items():
            out[f"motor_{name}"] = pty.path
        return out

    def links(self) -> dict[str, str]:
        """Stable symlink paths in run_dir (empty without a run_dir)."""
        if self.run_dir is None:
            return {}
        return {k: str(self.run_dir / k) for k in self.paths()}

    def write_manifest(self) -> Path:
        assert self.run_dir is not None
        doc = {"pid": os.getpid(), "devices": self.paths(), "links": self.links(),
               "baud_rate": sb.BAUD_RATE, "counts_per_unit": self.k}
        path = self.run_dir / "devices.yaml"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(yaml.safe_dump(doc, sort_keys=True), encoding="utf-8")
        os.replace(tmp, path)
        return path

    # -------------------------------------------------------------------- I/O
    def poll(self) -> None:
        """Serve the devices: motor commands in, encoders out, sensor frames every 10 ms."""
        sim = self.sim
        if self.boards:
            self._serve_boards()
        if self.sensor_pty is not None and sim.time + 1e-9 >= self._next_frame:
            self._next_frame += self.frame_period
            if self._next_frame < sim.time:
                self._next_frame = sim.time + self.frame_period
            frame = self.sensors.frame()
            self.sensor_pty.write(self.encoder.encode(frame, now_ms=int(sim.time * 1000) & 0xFFFFFFFF))
            self.stats.sensor_frames += 1

    def _measure(self, name: str, js: Mapping[str, tuple[float, float, float]]) -> tuple[float, float]:
        r = self.sim.robot
        pos, vel, _ = js[name]
        if name in (r.left_track_joint, r.right_track_joint):
            return pos * r.pulley_radius, vel * r.pulley_radius  # belt travel at the drive pulley, m
        return pos, vel

    def sensor_backlog(self) -> int:
        """Bytes written to the sensor board's device that no driver has read yet (0 when
        the driver is caught up, or when there is no sensor board)."""
        if self.sensor_pty is None:
            return 0
        try:
            raw = fcntl.ioctl(self.sensor_pty.slave, termios.FIONREAD, b"\0\0\0\0")
        except OSError:
            return 0
        return int(struct.unpack("i", raw)[0])

    def wait_for_boards(self, timeout: float, wake_fds: list[int] | None = None) -> list[int]:
        """Block up to ``timeout`` s (wall) until a driver writes to a board or one of
        ``wake_fds`` is readable; returns the readable ``wake_fds``."""
        fds = self._masters + list(wake_fds or [])
        if not fds:
            return []
        try:
            ready = select.select(fds, [], [], max(0.0, timeout))[0]
        except (OSError, ValueError):
            return []
        return [fd for fd in ready if fd in (wake_fds or [])]

    def serve_boards(self) -> None:
        """Answer the drivers' pending board commands without advancing anything (used while
        simulated time is held: the drivers' serial exchanges go on)."""
        if self.boards:
            self._serve_boards()

    def _serve_boards(self) -> None:
        sim = self.sim
        derailed = sim.tension.derailed
        try:  # one syscall for the four boards: which ones have bytes from a driver
            ready = set(select.select(self._masters, [], [], 0)[0])
        except (OSError, ValueError):
            ready = set(self._masters)
        js = sim.joint_state().as_dict() if ready else None
        for name, (pty, board) in self.boards.items():
            st = board.state
            if derailed and name in (sim.robot.left_track_joint, sim.robot.right_track_joint):
                st.faults |= mb.FAULT_DERAILED
            if pty.master in ready and js is not None:
                k = self.k[name]
                pos, vel = self._measure(name, js)  # encoders sampled when a command arrives
                st.position = int(round(pos * k))
                st.velocity = int(round(vel * k))
                data = pty.read()
                if data:
                    reply = board.feed(data)
                    if reply:
                        pty.write(reply)
                        self.last_command_time[name] = sim.time
                    self.stats.motor_commands[name] = st.commands
            board.check_watchdog()
            key = (st.enabled, st.mode, st.setpoint, st.velocity_limit)
            if self._applied.get(name) != key:
                self._applied[name] = key
                self._apply(name, st)

    def resync(self) -> None:
        """Apply every board's current command again at the next poll (after a robot reset)."""
        self._applied.clear()

    def _apply(self, name: str, st: BoardState) -> None:
        sim = self.sim
        k = self.k[name]
        if not st.enabled or st.mode == mb.MODE_DISABLED:
            sim.set_motor(name, 0)
        elif st.mode == mb.MODE_VELOCITY:
            sim.set_motor(name, 1, st.setpoint / k)
        elif st.mode == mb.MODE_POSITION:
            sim.set_motor(name, 2, st.setpoint / k, st.velocity_limit / k)
        else:
            sim.set_motor(name, 3)

    def close(self) -> None:
        if self.sensor_pty:
            self.sensor_pty.close()
        for pty, _ in self.boards.values():
            pty.close()
        if self.run_dir is not None:
            try:
                (self.run_dir / "devices.yaml").unlink()
            except OSError:
                pass
