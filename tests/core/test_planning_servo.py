"""Planned B2P2 (θ, l) paths are executable by the tension servo.

The b2p2 configuration's band is the belt band shrunk by the servo's margin (configs.py). Random
start/goal queries are planned, and each trajectory's waypoints are sent one after the other as
relaxed-mode position commands to the ROS-free servo (b2p2_core.servo.TensionServo), whose
set-points drive two motor models (as in tests/core/test_tension_servo_logic.py), integrated with
sub-steps. Checked: every waypoint is a target the servo takes unchanged (inside its inset band: no
target clamp) and its set-point reaches it exactly; no joint-limit clamp; no violation, no recovery;
the executed motion's exact perimeter bounds stay inside the servo's band; the robot ends at the goal.

What is not zero: the servo's reachable-box guard (box of the lagging measured posture and the
recent set-points) can shorten a single tick's step where the path runs along the upper band edge
while θ moves (LIMIT_TRACK_MAX on that tick; the next ticks go on to the same waypoint). Those ticks
are counted and bounded here (measured: 6 ticks in 40 queries, 11 943 ticks; see planner.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from b2p2_core import servo as S
from b2p2_core import tension
from b2p2_core.planning.configs import b2p2_config, servo_band_margin, servo_perimeter_margin
from b2p2_core.planning.model import hull_perimeter
from b2p2_core.planning.paving import cached_pave
from b2p2_core.planning.planner import Planner
from b2p2_core.robot import load_robot

R = load_robot()
EPS = 1 / 256
SUBSTEPS = 4
CLAMPS = (S.LIMIT_TRACK_MIN | S.LIMIT_TRACK_MAX | S.LIMIT_THETA_LOWER | S.LIMIT_THETA_UPPER
          | S.LIMIT_ELONGATION_LOWER | S.LIMIT_ELONGATION_UPPER)


@pytest.fixture(scope="module")
def planner(tmp_path_factory) -> Planner:
    pl = Planner(cached_pave(b2p2_config(), EPS, directory=tmp_path_factory.mktemp("cache"), progress=False))
    pl.config = b2p2_config()
    return pl


def test_band_is_the_belt_band_minus_the_servo_margin() -> None:
    full, cfg = b2p2_config(margin=0.0), b2p2_config()
    m = servo_band_margin()
    assert servo_perimeter_margin() == 0.0005  # b2p2_control/config/tension_servo.yaml
    assert m == pytest.approx((1 + S.TARGET_INSET) * 0.0005)
    assert cfg.track_min == pytest.approx(full.track_min + m) and cfg.track_max == pytest.approx(full.track_max - m)
    lo, hi = S.TensionServo(R, S.ServoConfig()).perimeter_limits()  # belt lengths, 2πr included
    d = R.wheel_circumference
    assert cfg.track_min + d > lo and cfg.track_max + d < hi


def queries(pl: Planner, k: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    g = pl.graph
    rng = np.random.default_rng(seed)
    main = np.flatnonzero(g.component == int(np.argmax(g.component_sizes)))
    out = []
    while len(out) < k:
        b = rng.choice(main, 2)
        s, e = rng.uniform(g.lo[b], g.hi[b])
        if abs(s[0] - e[0]) > 0.5:  # a real deformation, not a nudge
            out.append((s, e))
    return out


def execute(waypoints: np.ndarray) -> tuple[S.TensionServo, S.MotorModel, S.MotorModel, list[int], float, int]:
    """Drive the servo through the waypoints (joint values θ, l); returns the rig, the limit bits
    of the ticks that had any of CLAMPS, the worst distance of the executed perimeter to the servo
    band (m, > 0 inside) and the number of ticks."""
    servo = S.TensionServo(R, S.ServoConfig(initial_mode=S.MODE_RELAXED))
    dt = servo.config.period
    th = S.MotorModel(float(waypoints[0, 0]), tau=0.02, max_velocity=2.0, lower=R.front.lower, upper=R.front.upper)
    el = S.MotorModel(float(waypoints[0, 1]), tau=0.02, max_velocity=0.1, lower=R.elongation.lower,
                      upper=R.elongation.upper)
    lo_p, hi_p = servo.perimeter_limits()
    inset = S.TARGET_INSET * servo.config.perimeter_margin
    for w in waypoints:  # the servo's relaxed-mode target clamp (servo._move) leaves w unchanged
        band = tension.box_elongation_band(R, float(w[0]), float(w[0]), lo_p + inset, hi_p - inset)
        assert band[0] <= w[1] <= band[1], f"waypoint {w} outside the servo's target band {band}"
    clamps: list[int] = []
    ticks: list[int] = []
    worst = np.inf
    t = 0.0

    def tick(cmd: S.FrontPartInput) -> S.ServoState:
        nonlocal t, worst
        servo.command(cmd, t)
        servo.feedback(th.position, el.position, t)
        st = servo.step(t)
        m = {x.name: x for x in st.motors}
        prev = (th.position, el.position)
        for motor, name in ((th, R.front.name), (el, R.elongation.name)):
            motor.command(m[name].mode, m[name].setpoint, m[name].velocity_limit)
        for _ in range(SUBSTEPS):  # each joint moves linearly on a sub-step: the box bounds are exact
            th.advance(dt / SUBSTEPS)
            el.advance(dt / SUBSTEPS)
            pmin, pmax = tension.perimeter_box_bounds(R, prev[0], th.position, prev[1], el.position)
            worst = min(worst, pmin - lo_p, hi_p - pmax)
            prev = (th.position, el.position)
        if st.active_limits & CLAMPS:
            clamps.append(st.active_limits & CLAMPS)
        ticks.append(1)
        t += dt
        return st

    for w in waypoints[1:]:
        cmd = S.FrontPartInput(mode=S.MODE_RELAXED, theta=float(w[0]), elongation=float(w[1]))
        for _ in range(2000):
            st = tick(cmd)
            if abs(st.theta_setpoint - w[0]) < 1e-9 and abs(st.elongation_setpoint - w[1]) < 1e-9:
                break
        else:
            raise AssertionError(f"servo set-point never reached waypoint {w}: {st.theta_setpoint}, "
                                 f"{st.elongation_setpoint}, limits {st.active_limits}")
    hold = S.FrontPartInput()  # keep-alive: nothing new
    for _ in range(100):
        tick(hold)
    return servo, th, el, clamps, worst, len(ticks)


def test_planned_paths_are_executed_by_the_servo(planner: Planner) -> None:
    cfg = planner.config
    full = b2p2_config(margin=0.0)
    guarded = total = 0
    for i, (s, g) in enumerate(queries(planner, 40, seed=11)):
        res = planner.plan(s, g, "astar", smooth=bool(i % 2))
        assert res.ok, res.message
        # the whole planned polyline keeps the servo margin (dense float samples)
        dense = np.concatenate([np.linspace(a, b, 200) for a, b in zip(res.points[:-1], res.points[1:])])
        per = np.array([hull_perimeter(cfg, q) for q in dense])
        assert per.min() >= full.track_min + servo_band_margin() - 1e-12
        assert per.max() <= full.track_max - servo_band_margin() + 1e-12
        joints = cfg.to_joint(res.points)
        servo, th, el, clamps, worst, n = execute(joints)
        # no joint-limit clamp at all; the perimeter guard at most shortens isolated ticks
        assert all(c & ~(S.LIMIT_TRACK_MIN | S.LIMIT_TRACK_MAX) == 0 for c in clamps), (i, clamps)
        guarded += len(clamps)
        total += n
        assert servo.counters["violations"] == 0 and servo.counters["recoveries"] == 0
        assert worst >= 0.0, f"query {i}: executed perimeter {worst * 1e3:.3f} mm outside the servo band"
        assert th.position == pytest.approx(joints[-1, 0], abs=1e-4)
        assert el.position == pytest.approx(joints[-1, 1], abs=1e-5)
    print(f"{guarded} guarded ticks of {total}")
    assert guarded <= 0.002 * total, f"{guarded} guarded ticks of {total}"


def test_the_full_belt_band_would_plan_into_the_servo_margin(planner: Planner) -> None:
    """The review's finding, as a control: planned on the unshrunk band, some of the same queries
    pass within the servo's margin of a belt limit (so the check above is not vacuous)."""
    full = b2p2_config(margin=0.0)
    pl = Planner(cached_pave(full, EPS, directory=None, progress=False, use_cache=False))
    closest = np.inf
    for i, (s, g) in enumerate(queries(pl, 40, seed=11)):  # the queries of the test above
        res = pl.plan(s, g, "astar", smooth=bool(i % 2))
        assert res.ok, res.message
        dense = np.concatenate([np.linspace(a, b, 200) for a, b in zip(res.points[:-1], res.points[1:])])
        per = np.array([hull_perimeter(full, q) for q in dense])
        closest = min(closest, per.min() - full.track_min, full.track_max - per.max())
    print(f"closest approach to a belt limit on the full band: {closest * 1e3:.3f} mm")
    assert 0.0 <= closest < servo_perimeter_margin()
