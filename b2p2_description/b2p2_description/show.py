"""`ros2 run b2p2_description show`: print the installed description's key figures."""

from __future__ import annotations

import argparse
import math
import sys

from b2p2_core.robot import load_robot
from b2p2_core.tension import tensioned_elongation, tensioned_theta_limit

from . import robot_yaml_path, urdf_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Print B2P2's installed URDF path and key parameters.")
    parser.add_argument("--urdf", action="store_true", help="print the URDF itself")
    args = parser.parse_args(argv)
    if args.urdf:
        sys.stdout.write(urdf_path().read_text(encoding="utf-8"))
        return 0
    r = load_robot(robot_yaml_path())
    print(f"urdf: {urdf_path()}\nyaml: {r.source}")
    print(f"total mass: {r.total_mass:.6f} kg; L1 = {r.axle_1_2} m, L2 = {r.axle_2_3_min} m, r = {r.pulley_radius} m")
    print(f"track: K = {r.track_nominal_length:.4f} m, band [{r.track_min_length:.4f}, {r.track_max_length:.4f}] m")
    print(f"tensioned law: f(0) = {float(tensioned_elongation(r, 0.0)):.4f} m, "
          f"|theta| <= {math.degrees(tensioned_theta_limit(r)):.2f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
