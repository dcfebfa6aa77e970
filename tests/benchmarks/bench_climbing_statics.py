"""Static riser limit of the planar B2P2 model: how far ahead of the nosing the CoG can get.

    ./b2p2 bench climbing_statics

For a single riser of height h, the rear pulley on the floor and the belly on the nosing (the
pose from which the rear must lift: the CoG must pass the nosing while pulley 1 is still down),
the best horizontal margin "CoG ahead of the nosing" over every chassis pitch (5-80 deg, 0.5 deg
steps) and front-part angle (-90..+90 deg, 5 deg steps, l = the relaxed elongation; pulley 3 may
not be below the tread it is over). A negative margin: no controller can get over h. The second
table keeps the front part at theta >= 0: bent under the chassis line it levers the chassis up
(in both simulators), and that table's zero crossing is where the rigid simulator's limit is.

Rows: the chassis CoG of Appendix B.3 (offset (0, 0)) and the shared calibration of the robot
YAML (``model_calibration.chassis_cog_offset``); a rigid belly (the quasi-static simulator
today) and a slack belly whose span a nosing presses in (thesis §3.1.2.1: in relaxed mode "the
chassis hugs the obstacle ... and lowers the CoG"): the belt T1-N-T2 takes up the slack, so
the nosing sits inside the chord by the simulator's ``hug_depth`` (the ellipse of the slack,
capped, tapered toward the pulleys); 1 cm of slack is what the climber keeps. The thesis's robot
climbs 10 x 0.20 x 0.25 and clears a 0.35 m step.
"""

from __future__ import annotations

import argparse

import numpy as np

from b2p2_core.climbing.model import Calibration, PlanarRobot, axles_and_cog, hug_depth
from b2p2_core.robot import load_robot


def best_margin(m: PlanarRobot, rise: float, slack: float,
                theta_min_deg: float = -90.0) -> tuple[float, float, float]:
    """(margin m, pitch deg, theta deg) of the best pose; margin -inf if none is admissible.

    The belly gives as the simulator's :func:`hug_depth` with slack ``slack`` and the model's
    ``hug_max_depth`` (0: rigid)."""
    best = (-np.inf, np.nan, np.nan)
    r, l1 = m.r, m.l1
    for beta in np.radians(np.arange(5.0, 80.0, 0.5)):
        for theta in np.radians(np.arange(theta_min_deg, 91.0, 5.0)):
            l = float(m.relaxed_elongation(theta))
            depth = 0.0
            s = np.nan
            for _ in range(20):  # the nosing's abscissa on the belly and the depth it presses in
                s = (rise - r + (r - depth) * np.cos(beta)) / np.sin(beta)
                if not 0.0 < s < l1:
                    break
                depth = float(hug_depth(m, s, slack))
            if not 0.0 < s < l1:
                continue
            x1 = -(s * np.cos(beta) + (r - depth) * np.sin(beta))  # nosing at x = 0
            xs, zs, gx, _ = axles_and_cog(m, np.array(x1), np.array(r), np.array(beta), np.array(theta),
                                          np.array(l))
            if (xs[2] > 0 and zs[2] - r < rise - 0.003) or (xs[2] < 0 and zs[2] - r < -0.003):
                continue  # pulley 3 inside the tread or the floor
            if float(gx) > best[0]:
                best = (float(gx), float(np.degrees(beta)), float(np.degrees(theta)))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rises", default="0.15,0.20,0.22,0.25,0.30,0.35")
    args = ap.parse_args()
    rises = [float(v) for v in args.rises.split(",")]
    robot = load_robot()
    rows = [("B.3 CoG", (0.0, 0.0)), ("calibrated CoG", None)]
    bellies = [("rigid belly", 0.0, 0.0), ("slack belly (1 cm, <= 4 cm)", 0.01, 0.04),
               ("slack belly (2 cm, <= 6 cm)", 0.02, 0.06)]
    for tmin, what in ((-90.0, "front part at any angle"),
                       (0.0, "front part not below the chassis line (theta >= 0): what climbs in the simulators")):
        print(f"\nbest CoG margin ahead of the nosing, cm (rear pulley on the floor, belly on the nosing); {what}")
        print(f"{'model':56s}" + "".join(f"{f'h={h:.2f}':>9s}" for h in rises))
        for name, off in rows:
            for bname, slack, cap in bellies:
                m = PlanarRobot.from_robot(robot, Calibration(chassis_cog_offset=off, hug_max_depth=cap))
                cells = [best_margin(m, h, slack, tmin)[0] * 100 for h in rises]
                label = f"{name} {tuple(round(c, 3) for c in m.cog_chassis)}, {bname}"
                print(f"{label:56s}" + "".join(f"{c:9.1f}" for c in cells))


if __name__ == "__main__":
    main()
