"""The real bringup executable on small systems of real processes: exit codes, summary, DDS environment.

The processes are Python scripts installed as the executables of a throw-away ament package
(``<tmp>/prefix/lib/b2p2_fake/<name>``, found through AMENT_PREFIX_PATH exactly as `ros2 run`
finds any package), so the bringup starts them the way it starts the real nodes. None of
them uses DDS.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("ament_index_python")
from ros_harness import installed_executable, wait_for  # noqa: E402

from b2p2_core.bringup.dds import derived_domain_id, login_name  # noqa: E402

PKG = "b2p2_fake"
SCRIPTS = {
    # Exits 0 on SIGINT, as every node must.
    "clean": """
signal.signal(signal.SIGINT, lambda *_: sys.exit(0))
ready()
""",
    # Dies from SIGSEGV when asked to stop (a crash in a node's shutdown).
    "segv_on_sigint": """
def crash(*_):
    signal.signal(signal.SIGSEGV, signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGSEGV)
signal.signal(signal.SIGINT, crash)
ready()
""",
    # Ignores SIGINT; SIGTERM (default action) ends it.
    "ignore_sigint": """
signal.signal(signal.SIGINT, signal.SIG_IGN)
ready()
""",
    # Ignores SIGINT and SIGTERM while its main thread sleeps in a function of its own.
    "stuck_stop": """
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
def hangs_in_its_stop():
    ready()
hangs_in_its_stop()
""",
    # Dies from SIGSEGV right after it said it was ready.
    "segv_now": """
print("ready", flush=True)
signal.signal(signal.SIGSEGV, signal.SIG_DFL)
os.kill(os.getpid(), signal.SIGSEGV)
""",
    # The mission: exits at once with the code it is given.
    "mission": """
sys.exit(int(sys.argv[1]))
""",
    # Writes its environment to the file it is given, then runs like "clean".
    "env_dump": """
signal.signal(signal.SIGINT, lambda *_: sys.exit(0))
Path(sys.argv[1]).write_text(json.dumps(dict(os.environ)))
ready()
""",
    # Writes the CPUs it and a thread it starts may run on to the file it is given, then runs like "clean".
    "affinity_dump": """
import threading
signal.signal(signal.SIGINT, lambda *_: sys.exit(0))
seen = {}
t = threading.Thread(target=lambda: seen.update(thread=sorted(os.sched_getaffinity(0))))
t.start(); t.join()
Path(sys.argv[1]).write_text(json.dumps({"process": sorted(os.sched_getaffinity(0)), **seen}))
ready()
""",
}
PRELUDE = """\
import json, os, resource, signal, sys
from pathlib import Path
resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # no core file from the SIGSEGV scripts


def ready():
    print("ready", flush=True)
    while True:
        signal.pause()
"""


@pytest.fixture(scope="module")
def fake_prefix(tmp_path_factory) -> Path:
    """An ament prefix holding the package b2p2_fake with the scripts above as executables."""
    prefix = tmp_path_factory.mktemp("prefix")
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / PKG).write_text("")
    (prefix / "share" / PKG).mkdir()
    lib = prefix / "lib" / PKG
    lib.mkdir(parents=True)
    for name, body in SCRIPTS.items():
        exe = lib / name
        exe.write_text(f"#!{sys.executable}\n{PRELUDE}{body}")
        exe.chmod(0o755)
    return prefix


def _proc(name: str, executable: str, **kw) -> dict:
    return {"name": name, "package": PKG, "executable": executable, **kw}


def _system(tmp_path: Path, processes: list[dict]) -> Path:
    path = tmp_path / "system.yaml"
    path.write_text(yaml.safe_dump({"modes": ["sim", "teleop", "hardware"], "processes": processes}))
    return path


class Run:
    """A finished bringup: exit code, output, run directory."""

    def __init__(self, code: int, out: str, run_dir: Path) -> None:
        self.code, self.out, self.run_dir = code, out, run_dir

    def stopped(self) -> dict[str, str]:
        """The summary line ``bringup: stopped: a=0, b=-11 (SIGSEGV)`` as {name: label}."""
        m = re.search(r"^bringup: stopped: (.*)$", self.out, re.M)
        assert m, self.out
        return dict(item.split("=", 1) for item in m.group(1).split(", "))

    def env_of(self, name: str) -> dict[str, str]:
        return json.loads((self.run_dir / f"env_{name}.json").read_text())


def _start(processes, fake_prefix: Path, tmp_path: Path, system: Path, *args: str,
           env: dict[str, str] | None = None, unset: tuple[str, ...] = (), tag: str = "run"):
    """Start the bringup on ``system`` (run directory ``<tmp>/<tag>``); ``unset``: variables it must not see."""
    run_dir = tmp_path / tag
    prefixes = f"{fake_prefix}{os.pathsep}{os.environ['AMENT_PREFIX_PATH']}"
    argv = ["env", *(f"--unset={k}" for k in unset),  # the harness starts from os.environ
            installed_executable("b2p2_control", "bringup"), "--system", str(system), "--run-dir", str(run_dir),
            "--joystick", "no", *args]
    proc = processes.start(argv, name=f"bringup_{tag}", env={"AMENT_PREFIX_PATH": prefixes, **(env or {})})
    return proc, run_dir


def _bringup(processes, fake_prefix, tmp_path, system, *args, **kw) -> Run:
    proc, run_dir = _start(processes, fake_prefix, tmp_path, system, *args, **kw)
    code = proc.proc.wait(timeout=60)
    return Run(code, proc.output(), run_dir)


_CLEAN = _proc("clean", "clean", ready_log="ready")
_MISSION_OK = _proc("mission", "mission", args=["0"], until=True)

#: (processes, bringup arguments, exit code, how each process stopped, texts the output has, regular
#: expressions it does not match)
STOP_CASES = {
    "a_clean_stop_of_a_successful_mission_is_exit_0": (
        [_CLEAN, _MISSION_OK], (), 0, {"clean": "0", "mission": "0"}, [], ["unclean stop"]),
    "a_process_dying_from_a_signal_at_the_stop_fails_the_run": (  # the mission succeeded, the stop did not
        [_CLEAN, _proc("b2p2_sim", "segv_on_sigint", ready_log="ready"), _MISSION_OK], (), 4,
        {"clean": "0", "b2p2_sim": "-11 (SIGSEGV)", "mission": "0"},
        ["bringup: unclean stop: b2p2_sim died from SIGSEGV (-11)"], []),
    "a_process_ignoring_sigint_is_killed_and_reported": (
        [_CLEAN, _proc("stubborn", "ignore_sigint", ready_log="ready"), _MISSION_OK], ("--stop-timeout", "3"), 4,
        {"clean": "0", "stubborn": "-15 (SIGTERM)", "mission": "0"},
        ["stubborn did not stop on SIGINT, killed (SIGTERM)"], ["unclean stop:.*clean"]),  # clean stopped on SIGINT
    "the_missions_failure_code_wins_and_the_crash_is_still_reported": (
        [_proc("b2p2_sim", "segv_on_sigint", ready_log="ready"), _proc("mission", "mission", args=["3"], until=True)],
        (), 3, {"b2p2_sim": "-11 (SIGSEGV)", "mission": "3"}, ["b2p2_sim died from SIGSEGV (-11)"], []),
    "a_required_process_dying_from_a_signal_names_it": (
        [_CLEAN, _proc("b2p2_sim", "segv_now", ready_log="ready", required=True)], (), 1,
        {"clean": "0", "b2p2_sim": "-11 (SIGSEGV)"}, ["bringup: required process b2p2_sim exited (-11 (SIGSEGV))"], []),
}


@pytest.mark.parametrize("case", sorted(STOP_CASES))
def test_how_the_processes_stopped_decides_the_exit_code_and_the_report(case, processes, fake_prefix, tmp_path):
    procs, args, code, stopped, said, unsaid = STOP_CASES[case]
    run = _bringup(processes, fake_prefix, tmp_path, _system(tmp_path, procs), *args)
    assert run.code == code, run.out
    assert run.stopped() == stopped
    for text in said:
        assert text in run.out
    for pattern in unsaid:
        assert not re.search(pattern, run.out, re.DOTALL), pattern


def test_a_stuck_stop_writes_every_threads_stack_to_the_log_before_the_kill(processes, fake_prefix, tmp_path):
    system = _system(tmp_path, [_proc("stuck", "stuck_stop", ready_log="ready"),
                                _proc("mission", "mission", args=["0"], until=True)])
    run = _bringup(processes, fake_prefix, tmp_path, system, "--stop-timeout", "1")
    assert run.code == 4, run.out
    assert run.stopped() == {"stuck": "-6 (SIGABRT)", "mission": "0"}
    assert "stuck did not stop on SIGINT, killed (SIGABRT)" in run.out
    log = (run.run_dir / "logs" / "stuck.log").read_text()
    assert "Fatal Python error: Aborted" in log and "in hangs_in_its_stop" in log, log


@pytest.mark.parametrize("crash, expected", [(False, 128 + signal.SIGINT), (True, 4)], ids=["clean", "crash"])
def test_ctrl_c(processes, fake_prefix, tmp_path, crash, expected):
    procs = [_proc("clean", "clean", ready_log="ready")]
    if crash:
        procs.append(_proc("b2p2_sim", "segv_on_sigint", ready_log="ready"))
    proc, run_dir = _start(processes, fake_prefix, tmp_path, _system(tmp_path, procs))
    last = run_dir / "logs" / f"{procs[-1]['name']}.log"
    wait_for(lambda: last.exists() and "ready" in last.read_text(), timeout=30, what="every process ready")
    os.kill(proc.pid, signal.SIGINT)
    code = proc.proc.wait(timeout=30)
    out = proc.output()
    assert code == expected, out
    assert "bringup: interrupted by signal 2 (SIGINT)" in out
    assert ("b2p2_sim=-11 (SIGSEGV)" in out) == crash, out


# DDS: what every process of the run gets. One dumper per host; the mission, on the last host
# started, ends the run once both have written their environment.
def _dumpers(tmp_path: Path, hosts: str = "both") -> Path:
    procs = [_proc(h, "env_dump", args=[f"${{run_dir}}/env_{h}.json"], ready_log="ready", host=h)
             for h in ("robot", "operator")]
    last = "robot" if hosts == "robot" else "operator"
    return _system(tmp_path, [*procs, _proc("mission", "mission", args=["0"], until=True, host=last)])


@pytest.mark.parametrize("mode, hosts, expected, opened", [
    ("sim", "both", "LOCALHOST", ""),
    ("teleop", "both", "LOCALHOST", ""),
    ("hardware", "both", "SUBNET", "hardware mode"),
    ("sim", "robot", "SUBNET", "--hosts robot alone: operator on another machine"),
    ("teleop", "operator", "SUBNET", "--hosts operator alone: robot on another machine"),
])
def test_processes_get_the_modes_discovery_range_and_the_tests_domain(processes, fake_prefix, tmp_path,
                                                                      mode, hosts, expected, opened):
    domain = os.environ["ROS_DOMAIN_ID"]  # this test session's own (conftest)
    run = _bringup(processes, fake_prefix, tmp_path, _dumpers(tmp_path, hosts), "--mode", mode, "--hosts", hosts)
    assert run.code == 0, run.out
    started = ["robot", "operator"] if hosts == "both" else [hosts]
    assert run.stopped() == {**{h: "0" for h in started}, "mission": "0"}
    for name in started:
        env = run.env_of(name)
        assert env["ROS_DOMAIN_ID"] == domain and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == expected, name
        assert "ROS_LOCALHOST_ONLY" not in env
    start = [line for line in run.out.splitlines() if line.startswith(f"bringup: mode {mode}, {len(started) + 1} processes")]
    assert len(start) == 1, run.out
    assert f"DDS domain {domain} (ROS_DOMAIN_ID of the environment), discovery {expected} (" in start[0], run.out
    network = [line for line in run.out.splitlines() if "DDS discovery open to the subnet" in line]
    if opened:
        assert network == [f"bringup: DDS discovery open to the subnet ({opened}) on domain {domain} "
                           f"(ROS_DOMAIN_ID of the environment): every host of this system must use domain "
                           f"{domain} (--domain-id {domain} or ROS_DOMAIN_ID={domain})"], run.out
    else:
        assert not network, run.out


def test_a_process_of_a_cpu_set_and_its_threads_run_on_its_cpus_only(processes, fake_prefix, tmp_path):
    available = sorted(os.sched_getaffinity(0))
    path = tmp_path / "system.yaml"
    path.write_text(yaml.safe_dump({
        "modes": ["sim", "hardware"], "cpu_sets": {"control": {"hardware": [-1]}},
        "processes": [_proc(name, "affinity_dump", args=[str(tmp_path / f"cpus_{name}.json")], ready_log="ready",
                            **extra)
                      for name, extra in (("pinned", {"cpu_set": "control"}), ("free", {}))]
        + [_proc("mission", "mission", args=["0"], until=True)]}))
    run = _bringup(processes, fake_prefix, tmp_path, path, "--mode", "hardware", "--discovery-range", "LOCALHOST")
    assert run.code == 0, run.out
    pinned = json.loads((tmp_path / "cpus_pinned.json").read_text())
    assert pinned == {"process": [available[-1]], "thread": [available[-1]]}
    assert json.loads((tmp_path / "cpus_free.json").read_text())["process"] == available
    assert re.search(rf"started pinned \(pid \d+, CPU {available[-1]}\)", run.out), run.out
    dry = _bringup(processes, fake_prefix, tmp_path, path, "--mode", "hardware", "--dry-run", tag="dry")
    assert re.search(rf"^pinned: taskset -c {available[-1]} \S+/affinity_dump", dry.out, re.M), dry.out
    assert re.search(r"^free: \S+/affinity_dump", dry.out, re.M), dry.out


def test_domain_id_option_beats_the_environment(processes, fake_prefix, tmp_path):
    theirs = "77" if os.environ["ROS_DOMAIN_ID"] != "77" else "78"
    run = _bringup(processes, fake_prefix, tmp_path, _dumpers(tmp_path), "--domain-id", theirs)
    assert run.code == 0, run.out
    assert run.env_of("robot")["ROS_DOMAIN_ID"] == run.env_of("operator")["ROS_DOMAIN_ID"] == theirs
    assert f"DDS domain {theirs} (--domain-id)" in run.out


def test_without_a_domain_the_login_name_chooses_one(processes, fake_prefix, tmp_path):
    run = _bringup(processes, fake_prefix, tmp_path, _dumpers(tmp_path), unset=("ROS_DOMAIN_ID",))
    assert run.code == 0, run.out
    expected = derived_domain_id(login_name())
    assert 1 <= expected <= 101
    assert run.env_of("robot")["ROS_DOMAIN_ID"] == str(expected)
    assert f"DDS domain {expected} (derived from login {login_name()!r})" in run.out


def test_environment_discovery_settings_are_replaced_or_kept(processes, fake_prefix, tmp_path):
    env = {"ROS_LOCALHOST_ONLY": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "198.18.0.9"}
    run = _bringup(processes, fake_prefix, tmp_path, _dumpers(tmp_path), "--mode", "hardware", env=env)
    assert run.code == 0, run.out
    child = run.env_of("robot")
    assert "ROS_LOCALHOST_ONLY" not in child  # Jazzy would let it override the range
    assert child["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET" and child["ROS_STATIC_PEERS"] == "198.18.0.9"
    assert "ROS_LOCALHOST_ONLY=1 of the environment removed" in run.out
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST of the environment replaced by SUBNET" in run.out
    kept = _bringup(processes, fake_prefix, tmp_path, _dumpers(tmp_path), "--mode", "hardware",
                    "--discovery-range", "localhost", env=env, tag="kept")
    assert kept.code == 0 and kept.env_of("robot")["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST", kept.out
    assert "open to the subnet" not in kept.out


@pytest.mark.parametrize("args, env", [(("--domain-id", "233"), {}), ((), {"ROS_DOMAIN_ID": "robot"})])
def test_bad_domain_ids_stop_the_bringup_before_it_starts_anything(processes, fake_prefix, tmp_path, args, env):
    run = _bringup(processes, fake_prefix, tmp_path, _dumpers(tmp_path), *args, env=env)
    assert run.code == 2 and "domain id" in run.out, run.out
    assert not run.run_dir.exists()
