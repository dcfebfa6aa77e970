"""Property: whatever the commands, the executed motion keeps the perimeter in [L_min, L_max].

Thousands of random command sequences (positions and rates, out-of-range and extreme
values, NaN = keep, mode switches, feedback drop-outs, an emergency stop) go through the
servo, whose set-points drive two motor models (first-order or pure rate-limited, the
lead screw and the hinge with different speeds and time constants, sometimes jammed),
with the measurement and the command delayed by whole ticks, measurement noise and a
position-loop steady-state error (both inside the perimeter margin). The motors are integrated
with several sub-steps per tick; on each sub-step each joint moves linearly, so the
exact perimeter bounds over the box of two consecutive sub-samples
(tension.perimeter_box_bounds) cover the continuous trajectory, not only the samples.
"""

from __future__ import annotations

import math
import random
from collections import deque

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from b2p2_core import servo as S
from b2p2_core import tension
from b2p2_core.robot import load_robot

R = load_robot()
SUBSTEPS = 4

finite_theta = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([math.nan, -1e9, 1e9, 0.0, 1.5, -1.5]))
finite_el = st.one_of(st.floats(-0.5, 0.7), st.sampled_from([math.nan, -1e9, 1e9, 0.0, 0.2]))
rates = st.one_of(st.floats(-10.0, 10.0), st.sampled_from([-1e12, 1e12, 0.0, 1e-9]))
command = st.builds(
    S.FrontPartInput,
    mode=st.sampled_from([S.MODE_KEEP, S.MODE_TENSIONED, S.MODE_RELAXED]),
    command_type=st.sampled_from([S.COMMAND_POSITION, S.COMMAND_RATE]),
    theta=finite_theta, elongation=finite_el, theta_rate=rates, elongation_rate=rates,
)
segment = st.tuples(
    command,
    st.integers(1, 40),                          # ticks the command is repeated
    st.sampled_from(["ok", "ok", "ok", "no_feedback", "silent", "estop"]),
    st.floats(0.0, 1.0),                         # speed factor of the motors during the segment
)
plant = st.fixed_dictionaries({
    "tau_theta": st.sampled_from([0.0, 0.005, 0.02, 0.08]),
    "tau_l": st.sampled_from([0.0, 0.005, 0.02, 0.08]),
    "v_theta": st.sampled_from([0.2, 1.0, 3.0]),
    "v_l": st.sampled_from([0.01, 0.05, 0.2]),
    "meas_delay": st.integers(0, 2),
    "cmd_delay": st.integers(0, 1),
    "start_mode": st.sampled_from([S.MODE_TENSIONED, S.MODE_RELAXED]),
    "theta0": st.floats(-1.5, 1.5),
    "el_frac": st.floats(0.0, 1.0),
    "noise": st.sampled_from([0.0, 0.0, 1e-6, 2e-5]),   # uniform measurement noise, rad and m
    "bias": st.sampled_from([0.0, 0.0, 3e-7, -3e-7, 1e-5]),  # position-loop steady-state error, m
})


def simulate(p, segments):
    delay = p["meas_delay"] + p["cmd_delay"]
    cfg = S.ServoConfig(initial_mode=p["start_mode"], feedback_latency=(delay + 0.5) * 0.01,
                        joint_timeout=0.05, command_timeout=0.1)
    servo = S.TensionServo(R, cfg)
    dt = cfg.period
    lo, hi = tension.box_elongation_band(R, p["theta0"], p["theta0"], *servo.perimeter_limits())
    el0 = lo + p["el_frac"] * (hi - lo)
    th = S.MotorModel(p["theta0"], tau=p["tau_theta"], max_velocity=p["v_theta"], lower=R.front.lower,
                      upper=R.front.upper)
    el = S.MotorModel(el0, tau=p["tau_l"], max_velocity=p["v_l"], lower=R.elongation.lower,
                      upper=R.elongation.upper)
    meas = deque([(th.position, el.position)] * (p["meas_delay"] + 1), maxlen=p["meas_delay"] + 1)
    rnd = random.Random(hash((p["theta0"], p["el_frac"], len(segments))))
    noise = p["noise"]
    pending = deque()
    t = 0.0
    worst = (math.inf, -math.inf)
    ticks = 0
    for cmd, n, cond, speed in segments:
        th.max_velocity, el.max_velocity = p["v_theta"] * speed, p["v_l"] * speed
        servo.emergency_stop(cond == "estop")
        for i in range(n):
            if cond != "silent":
                servo.command(cmd if i == 0 else S.FrontPartInput(command_type=cmd.command_type,
                                                                  theta_rate=cmd.theta_rate,
                                                                  elongation_rate=cmd.elongation_rate), t)
            servo.velocity(0.2, 0.1, t)
            if cond != "no_feedback":
                m_th, m_l = meas[0]
                servo.feedback(m_th + rnd.uniform(-noise, noise), m_l + rnd.uniform(-noise, noise), t)
            state = servo.step(t)
            ticks += 1
            m = {x.name: x for x in state.motors}
            pending.append((m[R.front.name], m[R.elongation.name]))
            if len(pending) > p["cmd_delay"]:
                mt, ml = pending.popleft()
                if cond != "estop":  # disabled motors are free: the servo claims nothing then
                    th.command(mt.mode, mt.setpoint, mt.velocity_limit)
                    el.command(ml.mode, ml.setpoint, ml.velocity_limit)
                else:
                    th.command(S.MOTOR_HOLD, 0.0)
                    el.command(S.MOTOR_HOLD, 0.0)
            prev = (th.position, el.position)
            for _ in range(SUBSTEPS):
                th.advance(dt / SUBSTEPS)
                el.advance(dt / SUBSTEPS)
                if p["bias"] and el.mode == S.MOTOR_POSITION and abs(el.position - el.setpoint) < 1e-4:
                    # the loop settles a hair off its set-point (model error inside the margin)
                    el.position = min(max(el.setpoint + p["bias"], R.elongation.lower), R.elongation.upper)
                pmin, pmax = tension.perimeter_box_bounds(R, prev[0], th.position, prev[1], el.position)
                worst = (min(worst[0], pmin), max(worst[1], pmax))
                assert R.track_min_length <= pmin and pmax <= R.track_max_length, (
                    f"perimeter out of [{R.track_min_length}, {R.track_max_length}]: {pmin}..{pmax} at t={t:.2f} "
                    f"theta {prev[0]}->{th.position} l {prev[1]}->{el.position} mode {servo.mode}")
                assert R.front.lower <= th.position <= R.front.upper
                assert R.elongation.lower <= el.position <= R.elongation.upper
                prev = (th.position, el.position)
            meas.append((th.position, el.position))
            t += dt
    assert servo.counters.violations == 0
    return worst, ticks


@settings(max_examples=2500, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(p=plant, segments=st.lists(segment, min_size=1, max_size=10))
def test_no_perimeter_violation_along_the_executed_motion(p, segments):
    simulate(p, segments)


def test_the_property_test_is_not_vacuous():
    """The same rig without the servo's box check does violate: the check is what protects."""
    p = {"tau_theta": 0.0, "tau_l": 0.08, "v_theta": 3.0, "v_l": 0.05, "meas_delay": 0, "cmd_delay": 0,
         "start_mode": S.MODE_TENSIONED, "theta0": 1.3, "el_frac": 0.5, "noise": 0.0, "bias": 0.0}
    segs = [(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=1.3), 10, "ok", 1.0),
            (S.FrontPartInput(theta=0.0), 150, "ok", 1.0)]
    worst, _ = simulate(p, segs)  # with the check: fine
    assert worst[1] <= R.track_max_length
    original = S.TensionServo._candidate

    def unchecked(self, s, d_theta, l_target_at, box, dt):
        ok, th_n, ln, bits, want = original(self, s, d_theta, l_target_at, box, dt)
        return True, th_n, l_target_at(th_n, s), bits, want  # follow f(θ) blindly

    S.TensionServo._candidate = unchecked
    try:
        try:
            simulate(p, segs)
        except AssertionError as exc:
            assert "perimeter out of" in str(exc)
        else:
            raise AssertionError("expected a violation without the box check")
    finally:
        S.TensionServo._candidate = original
