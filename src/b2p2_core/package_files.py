"""Finding a file a ROS package installs, ROS-free: installed share dirs, then this checkout.

``ros2 run`` users have the workspace sourced, so AMENT_PREFIX_PATH names the install
prefixes (``<prefix>/share/<package>/...``); tests and tools run from a source checkout,
where the package is the folder ``<checkout>/<package>/...``. Every default config, world,
URDF and artifact of the project is looked up the same way, in that order.
"""

from __future__ import annotations

import os
from pathlib import Path

_CHECKOUT_ANCHOR = Path(__file__).resolve()


def package_file_candidates(package: str, relative: str | os.PathLike[str]) -> list[Path]:
    """Where ``<package>/<relative>`` may be: each ament prefix's share dir, then the checkout.

    The checkout candidate is the first ``<ancestor>/<package>/<relative>`` that exists above
    this module (none if there is no such file).
    """
    rel = Path(relative)
    out = [Path(prefix) / "share" / package / rel
           for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep))]
    for parent in _CHECKOUT_ANCHOR.parents:
        cand = parent / package / rel
        if cand.exists():
            out.append(cand)
            break
    return out


def find_package_file(package: str, relative: str | os.PathLike[str], directory: bool = False) -> Path | None:
    """The first existing candidate (a file, or a directory with ``directory=True``), or None."""
    for cand in package_file_candidates(package, relative):
        if (cand.is_dir() if directory else cand.is_file()):
            return cand
    return None
