"""Rewrite the build machine's include paths in the ROS 2 wheels' CMake exports.

The PyPI wheels of ROS 2 Jazzy export CMake targets that name the include directories
of the machine that built them (/opt/python/cpXY-cpXY/include/pythonX.Y and that
machine's numpy include). CMake then refuses to generate any interface package
("includes non-existent path"). This replaces them with this interpreter's paths.
Idempotent: a second run finds nothing to change.

Usage: python fix_wheel_cmake_paths.py <venv>
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy


def main(venv: str) -> int:
    py_inc = sysconfig.get_paths()["include"]
    np_inc = numpy.get_include()
    pat_np = re.compile(r"/opt/python/cp\d+-cp\d+t?/lib/python[\d.]+/site-packages/numpy/(?:_core|core)/include")
    pat_py = re.compile(r"/opt/python/cp\d+-cp\d+t?/include/python[\d.]+t?")
    changed = 0
    for path in Path(venv, "share").glob("*/cmake/*.cmake"):
        text = path.read_text(encoding="utf-8")
        if "/opt/python/" not in text:
            continue
        new = pat_py.sub(py_inc, pat_np.sub(np_inc, text))
        if new != text:
            path.write_text(new, encoding="utf-8")
            changed += 1
    print(f"fix_wheel_cmake_paths: {changed} CMake file(s) rewritten", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
