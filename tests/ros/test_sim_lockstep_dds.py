"""Lockstep over real DDS: the simulator holds simulated time while a participant lags.

The test plays the tension servo: it publishes actuators/command stamped with the newest
/clock it has seen. While it does, simulated time advances; when it stops, simulated time
stops within the participant's lag; when it resumes, time goes on; when it stays silent
for lockstep_timeout wall seconds, the simulator declares it lost and goes on without it.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from ros_harness import python_node, spinning_node, wait_for

pytest.importorskip("pybullet")

LAG = 0.04       # lockstep_topic_lags of actuators/command
TIMEOUT = 2.0    # lockstep_timeout, s (wall)
STEP = 1.0 / 240


def test_simulated_time_waits_for_a_lagging_participant(processes, tmp_path: Path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock

    from b2p2_msgs.msg import ActuatorCommand

    processes.start(python_node(
        "b2p2_sim.nodes.sim", "--run-dir", str(tmp_path / "run"), "--ros-args",
        "-p", "world:=flat", "-p", "serial_devices:=false", "-p", "direct_io:=true", "-p", "real_time_factor:=0.0",
        "-p", "lockstep:=true", "-p", "lockstep_topics:=[actuators/command]", "-p", f"lockstep_topic_lags:=[{LAG}]",
        "-p", f"lockstep_timeout:={TIMEOUT}", "-p", "diagnostics_period:=0.2"), name="sim")
    with spinning_node("lockstep_test") as (node, spin):
        clock = {"t": -1.0}
        diag: list = []
        node.create_subscription(Clock, "/clock", lambda m: clock.__setitem__("t", m.clock.sec + 1e-9 * m.clock.nanosec),
                                 100)
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diag.extend(
            s for s in m.status if s.name == "b2p2_sim: simulation"), 20)
        pub = node.create_publisher(ActuatorCommand, "actuators/command", 10)
        state = {"servo": True, "stamp": -1.0}

        def servo_tick() -> None:
            if state["servo"] and clock["t"] >= 0 and clock["t"] > state["stamp"]:
                state["stamp"] = clock["t"]
                state.setdefault("first", clock["t"])
                msg = ActuatorCommand()
                sec = int(clock["t"])
                msg.header.stamp.sec, msg.header.stamp.nanosec = sec, int(round((clock["t"] - sec) * 1e9))
                pub.publish(msg)

        def spin_servo(dt: float) -> None:
            spin(dt)
            servo_tick()

        # As fast as possible (rtf 0) while the participant keeps up: time advances. (Until the
        # simulator has the servo's first stamp it runs free: the stack is not up yet, and that
        # first stamp can be older than simulated time by more than the lag.)
        wait_for(lambda: "first" in state and clock["t"] > state["first"] + 2.0, 60.0, spin_servo,
                 "simulated time advancing with the servo")
        # The servo stops: simulated time stops within its lag.
        state["servo"] = False
        last = state["stamp"]
        t_stop = time.monotonic()
        while time.monotonic() - t_stop < 1.0:
            spin(0.05)
        held = clock["t"]
        assert held <= last + LAG + 2 * STEP + 1e-6, (held, last)
        # It resumes: time goes on.
        state["servo"] = True
        wait_for(lambda: clock["t"] > held + 1.0, 30.0, spin_servo, "simulated time advancing again")
        # Silent for longer than lockstep_timeout: lost, time goes on without it.
        state["servo"] = False
        silent_from = clock["t"]
        wait_for(lambda: clock["t"] > silent_from + 1.0, 30.0, spin, "simulated time going on without a lost servo")
        wait_for(lambda: diag and "lockstep: not waiting for actuators/command" in diag[-1].message, 10.0, spin,
                 "the diagnostics naming the lost participant")
        values = {kv.key: kv.value for kv in diag[-1].values}
        assert values["lockstep actuators/command"].startswith("lost"), values
        assert float(values["lockstep_held_wall_s"]) >= TIMEOUT, values
