"""Benchmark of the pybullet simulator: real-time factor, headless, default stair world.

    ./b2p2 bench sim                 # default: thesis_real, physics.yaml as shipped
    ./b2p2 bench sim --iterations 30 60 100 --robustness
    ./b2p2 bench sim --risers        # the highest single curb the scripted climb clears, per track mode
    ./b2p2 bench sim --descent       # the scripted descent down the thesis grid, per front-part angle

For each solver-iteration count it runs the scripted climb (b2p2_core.sim.scripts) up the
default world (10 x 0.20 x 0.25) and prints: physics step, simulated time, wall time,
real-time factor of the physics alone (time inside Simulation.step) and of the whole loop
(script + ground truth every 50 ms + the node's per-step load: sensor board frames at
100 Hz with IR ray casts at 25 Hz), the outcome (steps climbed, tipped over, max
inclination) and a stability check: the robot parked on the stair for 5 s (tracks held)
must not creep (< 1 cm) nor gain energy. ``--risers`` sweeps single curbs (1.5 m landing
behind each) from 0.18 to 0.30 m at three belt speeds with the same script, tensioned and
relaxed (the belly hugs the nosing): the model's riser limit per track mode. ``--descent``
starts the robot on the top landing of each stair of the thesis grid, facing down, and runs
the scripted descent (b2p2_core.sim.scripts.ScriptedDescender) with the front part held at
each of ``--descent-thetas`` relative to the chassis line: outcome, steps descended, peak
nose-down pitch and pitch rate. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import time

from b2p2_core.climbing.model import Calibration
from b2p2_core.sim.engine import MODE_HOLD, Simulation
from b2p2_core.sim.params import load_sim_params
from b2p2_core.sim.scripts import ScriptedClimber
from b2p2_core.sim.sensors import SimSensors
from b2p2_core.sim.world import load_world, world_from_mapping


class TimedSim(Simulation):
    """Simulation that accounts the wall time spent inside physics steps."""

    physics_wall = 0.0

    def step(self, n: int = 1):  # type: ignore[override]
        t = time.perf_counter()
        out = super().step(n)
        self.physics_wall += time.perf_counter() - t
        return out


def climb(world_name: str, iterations: int | None, sub_steps: int | None, mass_model: str | None,
          start_x: float | None = None, speed: float = 0.2, node_load: bool = True, slack: float = 0.0) -> dict[str, float]:
    params = load_sim_params(mass_model=mass_model)
    if iterations:
        params = dataclasses.replace(params, solver_iterations=iterations)
    if sub_steps is not None:
        params = dataclasses.replace(params, sub_steps=sub_steps)
    world = load_world(world_name)
    if start_x is not None:
        world = dataclasses.replace(world, robot_start=(start_x, 0.0, 0.0))
    sim = TimedSim(world=world, params=params)
    sensors = SimSensors(sim) if node_load else None
    pol = ScriptedClimber(sim.robot, speed=speed, slack=slack)
    dt = params.time_step
    per_control = int(round(0.05 / dt))
    nos = world.nosings()
    x_end = nos[-1, 0] + 0.5
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    c0 = pol.update(0.0, time=0.0, theta_measured=0.0)
    sim.command_front(c0.theta, c0.elongation)
    next_frame = 0.0
    max_incl = 0.0
    g = sim.ground_truth()
    while sim.time < 200.0:
        th = sim.joint_state().position[2]
        if sim.time > 2.5:
            cmd = pol.update(-g.pitch, g.yaw, g.position[1], g.position[0], sim.time, th)
            sim.command_tracks(cmd.left, cmd.right)
        else:
            cmd = pol.update(0.0, time=sim.time, theta_measured=th)
        sim.command_front(cmd.theta, cmd.elongation)
        for _ in range(per_control):
            sim.step(1)
            if sensors is not None and sim.time >= next_frame:
                next_frame += 0.01
                sensors.frame()
        g = sim.ground_truth()
        max_incl = max(max_incl, abs(g.pitch))
        if g.tipped_over or g.position[0] > x_end:
            break
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    out = {"sim_time": sim.time, "wall": wall, "cpu": cpu, "rtf_cpu": sim.time / cpu, "rtf_loop": sim.time / wall,
           "rtf_physics": sim.time / sim.physics_wall,
           "steps_per_s": sim.steps / sim.physics_wall, "steps_climbed": g.steps_climbed, "tipped": g.tipped_over,
           "max_incl_deg": math.degrees(max_incl), "done": g.position[0] > x_end}
    sim.close()
    return out


def parked_stability(iterations: int | None) -> dict[str, float]:
    """Robot driven onto the stair, then tracks held for 5 s: creep and energy."""
    params = load_sim_params()
    if iterations:
        params = dataclasses.replace(params, solver_iterations=iterations)
    world = world_from_mapping({"obstacles": [{"type": "stair", "stair": "thesis_real"}]})
    sim = Simulation(world=world, params=params)
    pol = ScriptedClimber(sim.robot, speed=0.2)
    while sim.time < 2.5:
        c0 = pol.update(0.0, time=sim.time, theta_measured=sim.joint_state().position[2])
        sim.command_front(c0.theta, c0.elongation)
        sim.step(12)
    g = sim.ground_truth()
    while g.steps_climbed < 4 and sim.time < 100:
        cmd = pol.update(-g.pitch, g.yaw, g.position[1], g.position[0], sim.time, sim.joint_state().position[2])
        sim.command_tracks(cmd.left, cmd.right)
        sim.command_front(cmd.theta, cmd.elongation)
        sim.step(12)
        g = sim.ground_truth()
    for n in (sim.robot.left_track_joint, sim.robot.right_track_joint):
        sim.set_motor(n, MODE_HOLD)
    sim.step(240)
    a = sim.ground_truth()
    vmax = 0.0
    for _ in range(50):
        sim.step(24)
        gg = sim.ground_truth()
        vmax = max(vmax, math.hypot(*gg.linear_velocity))
    b = sim.ground_truth()
    creep = math.dist(a.position, b.position)
    sim.close()
    return {"creep_m": creep, "max_speed_parked": vmax, "incl_deg": math.degrees(-b.pitch), "tipped": b.tipped_over}


def node_rtf(world: str, sim_time: float) -> dict[str, float]:
    """The ROS node itself (real_time_factor 0, serial devices on, nothing connected): its
    simulated seconds per wall and per CPU second, start-up included."""
    import os
    import resource
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "b2p2_sim.nodes.sim", "--world", world, "--real-time-factor", "0",
                        "--run-dir", d, "--ros-args", "-p", f"max_sim_time:={sim_time}"],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=os.environ.copy())
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": wall, "cpu": cpu, "rtf_wall": sim_time / wall, "rtf_cpu": sim_time / cpu}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="thesis_real")
    ap.add_argument("--iterations", type=int, nargs="*", default=[0], help="solver iterations (0 = physics.yaml)")
    ap.add_argument("--sub-steps", type=int, default=None)
    ap.add_argument("--mass-model", default=None)
    ap.add_argument("--robustness", action="store_true", help="also start offsets x speeds and the thesis masses")
    ap.add_argument("--risers", action="store_true",
                    help="also single curbs 0.18-0.30 m x speeds 0.10, 0.15, 0.20 m/s, tensioned and relaxed "
                         "(the model's riser limit per track mode)")
    ap.add_argument("--descent", action="store_true",
                    help="also the scripted descent of every grid stair from its top landing")
    ap.add_argument("--descent-thetas", default="0,-30,-50",
                    help="front-part angles (deg, relative to the chassis line; < 0 lowered) for --descent")
    ap.add_argument("--descent-speed", type=float, default=0.15, help="belt speed of --descent, m/s")
    ap.add_argument("--node", type=float, default=0.0, metavar="SIM_S",
                    help="also run the ROS node for SIM_S simulated seconds at real_time_factor 0")
    a = ap.parse_args()
    p = load_sim_params()
    import os

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.2f}, python {platform.python_version()} (wall-clock figures suffer from other loads; "
          "'per CPU s' divides by this process's CPU time)")
    print(f"world {a.world}; physics step {p.time_step:.6f} s (1/{1 / p.time_step:.0f}); default solver iterations "
          f"{p.solver_iterations}; mass model {a.mass_model or p.mass_model.name}; headless (DIRECT)")
    for it in a.iterations:
        r = climb(a.world, it or None, a.sub_steps, a.mass_model)
        s = parked_stability(it or None)
        print(f"iterations {it or p.solver_iterations:4d}: sim {r['sim_time']:6.1f} s wall {r['wall']:6.2f} s | "
              f"RTF physics {r['rtf_physics']:5.1f}x ({r['steps_per_s']:.0f} steps/s), RTF loop {r['rtf_loop']:5.1f}x "
              f"(per CPU s: {r['rtf_cpu']:5.1f}x) | "
              f"climbed {r['steps_climbed']}/10 done={r['done']} tipped={r['tipped']} max incl {r['max_incl_deg']:.1f} deg | "
              f"parked 5 s: creep {1000 * s['creep_m']:.1f} mm, max speed {s['max_speed_parked']:.3f} m/s, tipped={s['tipped']}")
    if a.node > 0:
        r = node_rtf(a.world, a.node)
        print(f"node (rtf 0, ptys open, robot idle): {a.node:.0f} s simulated in {r['wall']:.1f} s wall "
              f"({r['rtf_wall']:.1f}x), {r['cpu']:.1f} s CPU ({r['rtf_cpu']:.1f}x per CPU s), start-up included")
    if a.robustness:
        ok = 0
        n = 0
        for x0 in (-0.5, -0.3, -0.1, 0.0, 0.1, 0.2):
            for v in (0.15, 0.2, 0.3):
                r = climb(a.world, None, None, a.mass_model, start_x=x0, speed=v, node_load=False)
                n += 1
                ok += int(r["done"] and not r["tipped"])
                print(f"  start x {x0:.1f} m speed {v:.2f} m/s: climbed {r['steps_climbed']} tipped={r['tipped']} "
                      f"time {r['sim_time']:.1f} s max incl {r['max_incl_deg']:.1f}")
        print(f"robustness: {ok}/{n} climbs completed")
        for world in ("curb", "thesis_zmp", "thesis_training", "10x0.10x0.30"):
            r = climb(world, None, None, "thesis", node_load=False)
            print(f"thesis masses on {world}: climbed {r['steps_climbed']} done={r['done']} tipped={r['tipped']}")
    if a.risers:
        risers(a.mass_model)
    if a.descent:
        descent([float(v) for v in a.descent_thetas.split(",") if v.strip()], a.descent_speed)
    return 0


def descent(thetas: list[float], speed: float) -> None:
    """Every stair of the thesis grid from its top landing, facing down, with the scripted descent
    at each front-part angle (deg): descended / tipped, steps, peak nose-down pitch and rate."""
    from b2p2_core.climbing.stairsets import thesis_grid
    from b2p2_core.sim.scripts import run_descent
    from b2p2_core.sim.world import stair_world_mapping

    print(f"scripted descent at {speed:.2f} m/s, front part at " + ", ".join(f"{t:+.0f}" for t in thetas)
          + " deg to the chassis line (outcome, steps descended, peak nose-down pitch, peak pitch rate)")
    ok = {t: 0 for t in thetas}
    worst = {t: 0.0 for t in thetas}
    grid = thesis_grid()
    for st in grid:
        cells = []
        for t in thetas:
            w = world_from_mapping(stair_world_mapping(dataclasses.replace(st, start="top")))
            with Simulation(world=w) as sim:
                r = run_descent(sim, speed=speed, timeout=90.0, descent_theta=math.radians(t))
            good = bool(r["done"] and not r["tipped_over"])
            ok[t] += good
            worst[t] = max(worst[t], math.degrees(r["max_nose_down"]))
            cells.append(f"{t:+4.0f}: {'down' if good else 'TIPPED' if r['tipped_over'] else 'stopped'} "
                         f"{r['steps_descended']} {math.degrees(r['max_nose_down']):3.0f} deg "
                         f"{math.degrees(r['max_pitch_rate']):3.0f} deg/s")
        print(f"{st.name:<24} " + " | ".join(cells), flush=True)
    for t in thetas:
        print(f"front part {t:+.0f} deg: {ok[t]}/{len(grid)} descended, worst nose-down pitch {worst[t]:.0f} deg")


RISERS = (0.18, 0.20, 0.22, 0.24, 0.26, 0.28, 0.30)  # m, single curbs
RISER_SPEEDS = (0.10, 0.15, 0.20)  # m/s
#: (label, m of belt slack): tensioned (a taut, rigid belly) and the climber's relaxed mode
RISER_MODES = (("tensioned", 0.0), ("relaxed", float(Calibration().relaxed_slack)))


def risers(mass_model: str | None) -> None:
    """Single curbs x belt speeds x track modes with the scripted climb: the highest cleared."""
    for label, slack in RISER_MODES:
        print(f"{label} (slack {slack:.3f} m)\ncurb m | " + " | ".join(f"{v:.2f} m/s" for v in RISER_SPEEDS)
              + "   (outcome, max inclination)")
        limit, unbroken = 0.0, True
        for h in RISERS:
            cells, all_ok = [], True
            for v in RISER_SPEEDS:
                r = climb(f"1x{h:.2f}x1.5", None, None, mass_model, speed=v, node_load=False, slack=slack)
                ok = bool(r["done"] and not r["tipped"])
                all_ok &= ok
                cells.append(f"{'top' if ok else 'TIPPED' if r['tipped'] else 'stopped'} {r['max_incl_deg']:.0f} deg")
            unbroken &= all_ok
            limit = h if unbroken else limit
            print(f"{h:6.2f} | " + " | ".join(cells), flush=True)
        print(f"{label}: riser limit {limit:.2f} m (the highest curb cleared at every speed, every lower one too)")


if __name__ == "__main__":
    raise SystemExit(main())
