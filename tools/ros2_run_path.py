"""Find an executable where `ros2 run PKG EXE` looks for it, and optionally run it.

`ros2 run` resolves <prefix of PKG in the ament index>/lib/<PKG>/<EXE>. This does the
same with ament_index_python, so the project's own entry point (./b2p2 run) starts
exactly what a real Jazzy install would start. It does not replace or imitate ros2cli.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix


def executable_path(package: str, executable: str) -> Path:
    """<ament prefix of package>/lib/<package>/<executable>; raises if absent."""
    prefix = Path(get_package_prefix(package))
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise FileNotFoundError(f"no executable '{executable}' in package '{package}' ({path})")
    return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--exec", action="store_true", help="run it with the remaining arguments")
    parser.add_argument("package")
    parser.add_argument("executable")
    parser.add_argument("args", nargs=argparse.REMAINDER)
    ns = parser.parse_args()
    try:
        path = executable_path(ns.package, ns.executable)
    except (PackageNotFoundError, FileNotFoundError) as exc:
        print(f"b2p2 run: {exc}", file=sys.stderr)
        return 1
    if not ns.exec:
        print(path)
        return 0
    os.execv(str(path), [str(path), *ns.args])
    return 0  # not reached


if __name__ == "__main__":
    sys.exit(main())
