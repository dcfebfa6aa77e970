"""The main job (`./b2p2 sim [bringup options]`): the whole simulated B2P2 system.

It is `ros2 run b2p2_control bringup --mode sim` (see README.md, "Bringup"): simulator,
drivers on its serial devices, tension servo, stair climber, teleop, planner, recorder
and the climb mission, from b2p2_control/config/system.yaml. Any bringup option may
follow (`--mode teleop`, `--set world=curb_020`, `--dry-run`, ...).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ament_index_python.packages import get_package_prefix


def main() -> int:
    exe = Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bringup"
    root = Path(__file__).resolve().parents[1]
    os.environ.setdefault("B2P2_BAGS", str(root / "bags"))
    os.execv(str(exe), [str(exe), "--mode", "sim", *sys.argv[1:]])
    return 0  # not reached


if __name__ == "__main__":
    sys.exit(main())
