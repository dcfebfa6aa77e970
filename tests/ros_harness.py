"""Helpers for tests that run real ROS 2 nodes over real DDS.

Isolation: the session's conftest gives every pytest process its own ROS_DOMAIN_ID and
localhost-only discovery before rclpy is imported. Every child process is started in
its own process group and killed at teardown, and carries a token in its environment
(inherited by everything it starts) so that `processes_with_token` can check afterwards
that nothing it started is left, wherever it went (another group, session or namespace). No
sleeps as synchronisation: `wait_for` spins an executor until a condition holds or a deadline
passes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def isolate_ros_environment(domain_id: int) -> None:
    """Own DDS domain, discovery restricted to this machine's loopback."""
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; the range above replaces it
    os.environ.pop("ROS_STATIC_PEERS", None)
    os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")
    os.environ.setdefault("PYTHONUNBUFFERED", "1")


def wait_for(condition: Callable[[], bool], timeout: float, spin: Callable[[float], None] | None = None,
             what: str = "condition", context: Callable[[], str] | None = None) -> None:
    """Spin (or poll) until ``condition()`` is true; AssertionError after ``timeout`` s.

    ``context()``, if given, is appended to the failure message (e.g. a node's last state).
    """
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            extra = f"; {context()}" if context is not None else ""
            raise AssertionError(f"timed out after {timeout:.1f} s waiting for {what}{extra}")
        if spin is not None:
            spin(0.02)
        else:
            time.sleep(0.01)  # polling interval of a condition, not a synchronisation delay


TOKEN_VAR = "B2P2_TEST_PROCESS"
_tokens = iter(range(1, 1 << 62))


def processes_with_token(var: str, value: str) -> list[int]:
    """PIDs (zombies excluded) whose environment has ``var=value``: what a test started."""
    needle = f"{var}={value}".encode()
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            if (d / "stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                continue
            if needle in (d / "environ").read_bytes().split(b"\0"):
                out.append(int(d.name))
        except OSError:
            continue
    return out


class Process:
    """A child process in its own process group, stopped (SIGINT, then SIGKILL) on close."""

    def __init__(self, argv: Sequence[str], env: dict[str, str] | None = None, cwd: Path | None = None,
                 log: Path | None = None) -> None:
        self.argv = list(argv)
        self.log_path = log
        self.token = f"{os.getpid()}-{next(_tokens)}"
        out = open(log, "wb") if log else subprocess.DEVNULL  # noqa: SIM115
        self.proc = subprocess.Popen(self.argv, env={**os.environ, **(env or {}), TOKEN_VAR: self.token},
                                     cwd=str(cwd or ROOT),
                                     stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)
        if log:
            out.close()  # type: ignore[union-attr]

    @property
    def pid(self) -> int:
        return self.proc.pid

    def leftovers(self) -> list[int]:
        """PIDs of processes this one started (itself included) that still run."""
        return processes_with_token(TOKEN_VAR, self.token)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path and self.log_path.exists() else ""

    def send_signal(self, sig: int) -> None:
        if self.alive():
            os.killpg(self.proc.pid, sig)

    def finish(self, timeout: float, stop_timeout: float = 25.0) -> int:
        """Wait up to ``timeout`` s for the process to end by itself and return its exit code;
        on timeout stop it and fail with the end of its output. Always leaves nothing running."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.stop(timeout=stop_timeout)
            raise AssertionError(f"{Path(self.argv[0]).name} did not finish in {timeout:.0f} s\n"
                                 + self.output()[-3000:]) from None
        finally:
            self.stop(timeout=stop_timeout)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` to the group, wait, then SIGKILL what is left; returns the exit code."""
        if self.alive():
            try:
                os.killpg(self.proc.pid, sig)
                self.proc.wait(timeout=timeout)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # anything the child left in its group
        except ProcessLookupError:
            pass
        return self.proc.wait(timeout=timeout)


def serve_until_stopped(node, executor=None) -> None:
    """Spin ``node`` (on ``executor``, default an events executor like our nodes) until Ctrl-C or
    rclpy's shutdown, then destroy it and shut rclpy down: the main loop of a helper process."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    from b2p2_control.dds_teardown import destroy_nodes, exit_status, keep_participant

    keep_participant(node.context)  # rclpy's SIGINT handler may shut the context down first
    executor = EventsExecutor() if executor is None else executor
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()  # it holds the node otherwise
        if not destroy_nodes(node, context=node.context):
            exit_status(0)  # the participant's teardown deadlocked: the interpreter's exit would hang
        rclpy.try_shutdown()


def installed_executable(package: str, executable: str) -> str:
    """Where `ros2 run package executable` finds it: <ament prefix>/lib/<package>/<executable>."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / executable
    assert path.is_file(), f"{package}/{executable}: no executable at {path}"
    return str(path)


def python_node(module_or_script: str, *args: str) -> list[str]:
    """argv that runs a Python module (``-m pkg.mod``) or script with this interpreter."""
    if module_or_script.endswith(".py"):
        return [sys.executable, module_or_script, *args]
    return [sys.executable, "-m", module_or_script, *args]


@contextmanager
def spinning_node(name: str) -> Iterator[tuple[object, Callable[[float], None]]]:
    """An rclpy node in its own context; yields (node, spin(timeout_s))."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from b2p2_control.dds_teardown import destroy_nodes, keep_participant

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    keep_participant(ctx)
    node = rclpy.create_node(name, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, (lambda t: ex.spin_once(timeout_sec=t))
    finally:
        ex.shutdown()
        # a deadlocked participant teardown (dds_teardown) is left behind; the test goes on
        if destroy_nodes(node, context=ctx):
            rclpy.shutdown(context=ctx)


def live_children() -> list[int]:
    """PIDs of this process's living child processes (zombies excluded)."""
    me = os.getpid()
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) == me and fields[0] != "Z":
            out.append(int(d.name))
    return out


def actuator_command(**motors: tuple[int, float]):
    """A b2p2_msgs/ActuatorCommand of ``name=(mode, setpoint)`` per motor, with no velocity limit."""
    from b2p2_msgs.msg import ActuatorCommand, MotorCommand

    return ActuatorCommand(motors=[MotorCommand(name=name, mode=mode, setpoint=float(sp), velocity_limit=0.0)
                                   for name, (mode, sp) in motors.items()])
