"""The main job (`./b2p2 sim`): the simulated B2P2 with no hardware.

Until the bringup (issue 9) lands this runs what exists and says so: it prints the
installed robot description and lists the executables the workspace provides.
"""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata


def main() -> int:
    print("b2p2 main job: the full simulated bringup has not landed yet; running what exists.")
    subprocess.run([sys.executable, "-m", "b2p2_description.show"], check=True)
    print("\nexecutables (./b2p2 run PKG EXE, or ros2 run PKG EXE on a real Jazzy install):")
    for pkg in ("b2p2_core", "b2p2_description", "b2p2_control", "b2p2_planning", "b2p2_sim"):
        for ep in metadata.distribution(pkg).entry_points:
            if ep.group == "console_scripts":
                print(f"  {pkg:18s} {ep.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
