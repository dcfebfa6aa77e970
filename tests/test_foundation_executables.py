"""Every executable every package declares is where `ros2 run` looks, and answers --help."""

from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from importlib import metadata
from pathlib import Path

import pytest

pytest.importorskip("ament_index_python")
from ament_index_python.packages import get_package_prefix  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"b2p2_core": ROOT / "src", "b2p2_description": ROOT / "b2p2_description",
            "b2p2_control": ROOT / "b2p2_control", "b2p2_planning": ROOT / "b2p2_planning",
            "b2p2_sim": ROOT / "b2p2_sim"}


def declared() -> list[tuple[str, str]]:
    """(package, executable) for every console script of every workspace package."""
    out = []
    for pkg in PACKAGES:
        eps = metadata.distribution(pkg).entry_points
        out += [(pkg, ep.name) for ep in eps if ep.group == "console_scripts"]
    return sorted(out)


def test_node_modules_are_all_declared():
    """A module in <pkg>/nodes/ that is not installed means a stale build or a broken glob."""
    names = set(declared())
    for pkg, src in PACKAGES.items():
        for f in (src / pkg / "nodes").glob("*.py"):
            if not f.stem.startswith("_"):
                assert (pkg, f.stem) in names, f"{pkg}/nodes/{f.name} is not an installed executable"


def _help(item: tuple[str, str]) -> tuple[tuple[str, str], Path, int, str]:
    pkg, exe = item
    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    if not path.is_file():
        return item, path, -1, "missing"
    proc = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL, env=os.environ)
    return item, path, proc.returncode, proc.stdout + proc.stderr


def _bad_ros_arguments(item: tuple[str, str]) -> tuple[tuple[str, str], int, str]:
    pkg, exe = item
    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    proc = subprocess.run([str(path), "--ros-args", "-p", "x:="], capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL, env=os.environ)
    return item, proc.returncode, proc.stderr


def test_a_malformed_ros_argument_ends_with_a_message_not_a_traceback():
    """`-p name:=` with no value: rcl cannot parse it; every executable says so and exits 2 (the
    two without ROS arguments reject them as options)."""
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(_bad_ros_arguments, declared()))
    no_ros = {("b2p2_core", "generate_urdf"), ("b2p2_description", "show")}
    bad = [f"{pkg} {exe}: rc={rc}\n{err[-600:]}" for (pkg, exe), rc, err in results
           if rc != 2 or "Traceback" in err
           or ("unrecognized arguments" if (pkg, exe) in no_ros else "bad ROS arguments") not in err]
    assert not bad, "\n\n".join(bad)


def test_every_executable_is_where_ros2_run_looks_and_answers_help():
    items = declared()
    assert ("b2p2_description", "show") in items
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(_help, items))
    failures = []
    for (pkg, exe), path, rc, out in results:
        if rc != 0 or "usage" not in out.lower():
            failures.append(f"{pkg} {exe} ({path}): rc={rc}\n{out[-800:]}")
        else:
            assert os.access(path, os.X_OK)
    assert not failures, "\n\n".join(failures)


@pytest.mark.parametrize("pkg", ["b2p2_control", "b2p2_sim", "b2p2_planning"])
def test_a_node_process_loads_numpy_with_one_blas_thread(pkg):
    """OpenBLAS starts one spinning thread per core unless told otherwise; a node's package
    tells it (before rclpy's messages load numpy), and a value the user set is kept."""
    probe = (f"import os, {pkg}, numpy; numpy.ones((8, 8)) @ numpy.ones((8, 8)); "
             "print(os.environ['OPENBLAS_NUM_THREADS'], len(os.listdir('/proc/self/task')))")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run(["python3", "-c", probe], capture_output=True, text=True, env=env, timeout=60, check=True)
    assert out.stdout.split() == ["1", "1"], out.stdout + out.stderr
    kept = subprocess.run(["python3", "-c", probe], capture_output=True, text=True, timeout=60, check=True,
                          env={**env, "OPENBLAS_NUM_THREADS": "2"})
    assert kept.stdout.split()[0] == "2", kept.stdout + kept.stderr
