"""Property: whatever the commands and the timing, the executed motion keeps the perimeter in [L_min, L_max].

Random command sequences (positions and rates, out-of-range and extreme values, NaN = keep,
mode switches, silent command streams, emergency stops) go through the servo, whose set-points
drive two motor models (first-order or pure rate-limited, hinge and lead screw with different
speeds and time constants, slowed down or jammed per segment). The rig runs in continuous time:

* ticks: the servo's period with jitter, and ticks that come several periods late (the
  set-points in force then act that much longer);
* commands reach the motors a fixed transport delay after their tick;
* joint feedback is sampled on its own clock, delivered after a delay (fixed or varying,
  possibly out of order), with noise; drop-outs of any length, shorter and longer than
  ``joint_timeout``; with ``stamped`` the servo is given the sampling time and the delay may
  exceed ``feedback_latency``;
* a position loop that settles a hair off its set-point (inside the perimeter margin).

The motors are integrated in sub-steps of at most a quarter period between events; on each
sub-step each joint moves linearly, so the exact perimeter bounds over the box of two
consecutive sub-samples (tension.perimeter_box_bounds) cover the continuous trajectory.
"""

from __future__ import annotations

import heapq
import math
import random
from collections import deque

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from b2p2_core import servo as S
from b2p2_core import tension
from b2p2_core.robot import load_robot

R = load_robot()
DT = 0.01
H_MAX = DT / 4  # longest motor integration step, s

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
    st.booleans(),                               # joint feedback delivered (False: a drop-out)
    st.sampled_from(["ok", "ok", "ok", "silent", "estop"]),
    st.floats(0.0, 1.0),                         # speed factor of the motors during the segment
    st.sampled_from([0, 0, 0, 1, 2, 4, 12, 30]),  # the segment's first tick comes this many periods late
)
plant = st.fixed_dictionaries({
    "tau_theta": st.sampled_from([0.0, 0.005, 0.02, 0.08]),
    "tau_l": st.sampled_from([0.0, 0.005, 0.02, 0.08]),
    "v_theta": st.sampled_from([0.2, 1.0, 3.0]),
    "v_l": st.sampled_from([0.01, 0.05, 0.2]),
    "meas_period": st.sampled_from([0.005, 0.01, 0.02]),
    "meas_delay": st.sampled_from([0.0, 0.004, 0.01, 0.02, 0.06]),  # largest feedback age at delivery, s
    "meas_jitter": st.booleans(),    # each sample's delay uniform in [0, meas_delay] (may reorder them)
    "cmd_delay": st.sampled_from([0.0, 0.003, 0.01]),                # tick -> motor, s
    "stamped": st.booleans(),        # feedback carries its sampling time (measured_at)
    "tick_jitter": st.sampled_from([0.0, 0.3, 0.9]),               # fraction of a period
    "joint_timeout": st.sampled_from([0.03, 0.05, 0.2]),
    "start_mode": st.sampled_from([S.MODE_TENSIONED, S.MODE_RELAXED]),
    "theta0": st.floats(-1.5, 1.5),
    "el_frac": st.floats(0.0, 1.0),
    "noise": st.sampled_from([0.0, 0.0, 1e-6, 2e-5]),   # uniform measurement noise, rad and m
    "bias": st.sampled_from([0.0, 0.0, 3e-7, -3e-7, 1e-5]),  # position-loop steady-state error, m
})


def plant_params(**kw):
    """A plant dictionary with defaults (for the explicit examples)."""
    p = {"tau_theta": 0.02, "tau_l": 0.02, "v_theta": 1.0, "v_l": 0.05, "meas_period": 0.01, "meas_delay": 0.0,
         "meas_jitter": False, "cmd_delay": 0.0, "stamped": False, "tick_jitter": 0.0, "joint_timeout": 0.05,
         "start_mode": S.MODE_TENSIONED, "theta0": 0.0, "el_frac": 0.5, "noise": 0.0, "bias": 0.0}
    p.update(kw)
    return p


class Rig:
    """The servo, two motor models and the event timeline between them (times in s)."""

    def __init__(self, p):
        self.p = p
        # A2: feedback age + command transport <= feedback_latency (with stamps the age is known).
        age = 0.0 if p["stamped"] else p["meas_delay"]
        cfg = S.ServoConfig(initial_mode=p["start_mode"], feedback_latency=age + p["cmd_delay"],
                            joint_timeout=p["joint_timeout"], command_timeout=0.1)
        self.servo = S.TensionServo(R, cfg)
        lo, hi = tension.box_elongation_band(R, p["theta0"], p["theta0"], *self.servo.perimeter_limits())
        el0 = lo + p["el_frac"] * (hi - lo)
        self.th = S.MotorModel(p["theta0"], tau=p["tau_theta"], max_velocity=p["v_theta"], lower=R.front.lower,
                               upper=R.front.upper)
        self.el = S.MotorModel(el0, tau=p["tau_l"], max_velocity=p["v_l"], lower=R.elongation.lower,
                               upper=R.elongation.upper)
        self.rnd = random.Random(repr(sorted(p.items())))
        self.t = 0.0
        self.next_sample = 0.0
        self.arrivals: deque = deque()   # (arrival time, theta MotorOutput, l MotorOutput)
        self.deliveries: list = []       # heap of (delivery time, sampling time, θ, l)
        self.worst = (math.inf, -math.inf)

    def _integrate(self, t_end: float) -> None:
        """Advance both motors to t_end, checking the perimeter over every sub-step's box."""
        while self.t < t_end:
            h = min(H_MAX, t_end - self.t)
            prev = (self.th.position, self.el.position)
            self.th.advance(h)
            self.el.advance(h)
            if self.p["bias"] and self.el.mode == S.MOTOR_POSITION and abs(self.el.position - self.el.setpoint) < 1e-4:
                # the loop settles a hair off its set-point (model error inside the margin)
                self.el.position = min(max(self.el.setpoint + self.p["bias"], R.elongation.lower), R.elongation.upper)
            pmin, pmax = tension.perimeter_box_bounds(R, prev[0], self.th.position, prev[1], self.el.position)
            self.worst = (min(self.worst[0], pmin), max(self.worst[1], pmax))
            assert R.track_min_length <= pmin and pmax <= R.track_max_length, (
                f"perimeter out of [{R.track_min_length}, {R.track_max_length}]: {pmin}..{pmax} at t={self.t:.3f} "
                f"theta {prev[0]}->{self.th.position} l {prev[1]}->{self.el.position} mode {self.servo.mode}")
            assert R.front.lower <= self.th.position <= R.front.upper
            assert R.elongation.lower <= self.el.position <= R.elongation.upper
            self.t = self.t + h if t_end - self.t > h else t_end

    def run_until(self, t_tick: float, feedback: bool) -> None:
        """Play every event up to the tick at t_tick: command arrivals, samples, deliveries."""
        p, noise = self.p, self.p["noise"]
        while True:
            t_arr = self.arrivals[0][0] if self.arrivals else math.inf
            t_del = self.deliveries[0][0] if self.deliveries else math.inf
            t_next = min(t_arr, t_del, self.next_sample)
            if t_next > t_tick:
                break
            self._integrate(t_next)
            if t_next == t_arr:
                _, mt, ml = self.arrivals.popleft()
                if mt.mode == S.MOTOR_DISABLED:  # disabled motors are free: the servo claims nothing then
                    self.th.command(S.MOTOR_HOLD, 0.0)
                    self.el.command(S.MOTOR_HOLD, 0.0)
                else:
                    self.th.command(mt.mode, mt.setpoint, mt.velocity_limit)
                    self.el.command(ml.mode, ml.setpoint, ml.velocity_limit)
            elif t_next == self.next_sample:
                delay = p["meas_delay"] * (self.rnd.random() if p["meas_jitter"] else 1.0)
                heapq.heappush(self.deliveries, (t_next + delay, t_next,
                                                 self.th.position + self.rnd.uniform(-noise, noise),
                                                 self.el.position + self.rnd.uniform(-noise, noise)))
                self.next_sample += p["meas_period"]
            else:
                t_d, t_s, m_th, m_l = heapq.heappop(self.deliveries)
                if feedback:
                    if p["stamped"]:
                        self.servo.feedback(m_th, m_l, t_d, measured_at=t_s)
                    else:
                        self.servo.feedback(m_th, m_l, t_d)
        self._integrate(t_tick)

    def tick(self, t_tick: float) -> S.ServoState:
        """One servo tick; its motor commands leave for the motors."""
        state = self.servo.step(t_tick)
        m = {x.name: x for x in state.motors}
        self.arrivals.append((t_tick + self.p["cmd_delay"], m[R.front.name], m[R.elongation.name]))
        return state


def simulate(p, segments):
    """Run the segments; returns ((min, max) executed perimeter, ticks)."""
    rig = Rig(p)
    servo = rig.servo
    t = 0.0
    ticks = 0
    for cmd, n, feedback, cond, speed, late in segments:
        rig.th.max_velocity, rig.el.max_velocity = p["v_theta"] * speed, p["v_l"] * speed
        for i in range(n):
            if ticks:
                t += DT * (1.0 + p["tick_jitter"] * rig.rnd.uniform(-1.0, 1.0)) + (late * DT if i == 0 else 0.0)
            rig.run_until(t, feedback)
            servo.emergency_stop(cond == "estop")
            if cond != "silent":
                servo.command(cmd if i == 0 else S.FrontPartInput(command_type=cmd.command_type,
                                                                  theta_rate=cmd.theta_rate,
                                                                  elongation_rate=cmd.elongation_rate), t)
            servo.velocity(0.2, 0.1, t)
            rig.tick(t)
            ticks += 1
    rig.run_until(t + 0.5, feedback=True)  # let the last set-points play out
    assert servo.counters["violations"] == 0
    return rig.worst, ticks


@st.composite
def stale_at_a_band_edge(draw):
    """(plant, segments): l near a band edge, a drop-out in which l goes to that edge, then θ moves
    the edge towards l (towards 0 from the top of the band, away from 0 from its bottom).

    The hinge is faster than the lead screw, so when θ moves, the screw still lags towards
    set-points issued since the last sample: the case a box that forgets them gets wrong.
    """
    p = draw(plant)
    top = draw(st.sampled_from([True, True, True, False]))
    theta0 = draw(st.floats(0.5, 1.45)) * draw(st.sampled_from([1.0, -1.0]))
    if top:
        turn = theta0 * draw(st.floats(-0.9, 0.9))
    else:
        turn = math.copysign(min(1.5, abs(theta0) + draw(st.floats(0.1, 1.0))), theta0)
    p.update(start_mode=S.MODE_RELAXED, joint_timeout=0.2, theta0=theta0,
             el_frac=draw(st.floats(0.85, 1.0) if top else st.floats(0.0, 0.15)),
             tau_theta=0.0, v_theta=draw(st.sampled_from([1.0, 3.0])), tau_l=draw(st.sampled_from([0.02, 0.08])),
             meas_delay=draw(st.sampled_from([0.0, 0.004])), cmd_delay=draw(st.sampled_from([0.0, 0.003])))
    edge_l = 0.2 if top else 0.0
    late = st.sampled_from([0, 0, 3])
    segs = [(S.FrontPartInput(mode=S.MODE_RELAXED), draw(st.integers(1, 10)), True, "ok", 1.0, 0),
            (S.FrontPartInput(elongation=edge_l), draw(st.integers(3, 8)), False, "ok", 1.0, draw(late)),
            (S.FrontPartInput(theta=turn, elongation=draw(st.sampled_from([edge_l, math.nan]))),
             draw(st.integers(2, 12)), False, "ok", 1.0, draw(late)),
            (S.FrontPartInput(), 40, True, "ok", 1.0, 0)]
    return p, segs


# Segments are (command, ticks, feedback delivered, "ok" | "silent" | "estop", motor speed factor,
# periods the first tick is late). In a drop-out, l is raised (the lead screw lags) and then θ brought
# down with l along the top of the band; then the same with late ticks, delayed and reordered
# feedback, and with stamped samples.
DROP_OUT_RELAXED = (
    plant_params(start_mode=S.MODE_RELAXED, theta0=1.0, el_frac=0.95, tau_theta=0.0, tau_l=0.08, v_theta=3.0,
                 v_l=0.2, joint_timeout=0.2),
    [(S.FrontPartInput(mode=S.MODE_RELAXED, theta=1.0), 10, True, "ok", 1.0, 0),
     (S.FrontPartInput(elongation=0.2), 4, False, "ok", 1.0, 0),
     (S.FrontPartInput(theta=0.0, elongation=0.2), 15, False, "ok", 1.0, 0),
     (S.FrontPartInput(theta=0.0, elongation=0.2), 60, True, "ok", 1.0, 0)])
LATE_TICKS = (
    plant_params(start_mode=S.MODE_RELAXED, theta0=1.0, el_frac=0.85, tau_theta=0.0, tau_l=0.08, v_theta=3.0,
                 v_l=0.2, meas_delay=0.01, meas_jitter=True, cmd_delay=0.003, joint_timeout=0.2, tick_jitter=0.9),
    [(S.FrontPartInput(mode=S.MODE_RELAXED, theta=1.0), 10, True, "ok", 1.0, 0),
     (S.FrontPartInput(elongation=0.2), 8, True, "ok", 1.0, 2),
     (S.FrontPartInput(theta=0.0, elongation=0.2), 11, False, "ok", 1.0, 4),
     (S.FrontPartInput(theta=0.0, elongation=0.2), 60, True, "ok", 1.0, 12)])
STAMPED = ({**LATE_TICKS[0], "meas_delay": 0.06, "stamped": True}, LATE_TICKS[1])


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(p=plant, segments=st.lists(segment, min_size=1, max_size=8))
@example(p=DROP_OUT_RELAXED[0], segments=DROP_OUT_RELAXED[1])
@example(p=LATE_TICKS[0], segments=LATE_TICKS[1])
@example(p=STAMPED[0], segments=STAMPED[1])
def test_no_perimeter_violation_along_the_executed_motion(p, segments):
    simulate(p, segments)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(case=stale_at_a_band_edge())
def test_no_perimeter_violation_when_feedback_stops_at_a_band_edge(case):
    simulate(*case)


def test_the_property_test_is_not_vacuous():
    """The same rig without the servo's box check does violate: the check is what protects."""
    p = plant_params(tau_theta=0.0, tau_l=0.08, v_theta=3.0, theta0=1.3)
    segs = [(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=1.3), 10, True, "ok", 1.0, 0),
            (S.FrontPartInput(theta=0.0), 150, True, "ok", 1.0, 0)]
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
