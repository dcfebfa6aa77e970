"""Evaluate a stair-climbing controller: one stair, the thesis grid of Fig. 5.21, random stairs.

    ./b2p2 run b2p2_control evaluate_climber --stair thesis_real --picture /tmp/climb.png
    ./b2p2 run b2p2_control evaluate_climber --grid
    ./b2p2 run b2p2_control evaluate_climber --random 200 --seed 7
    ./b2p2 run b2p2_control evaluate_climber --policy hand --stair 10x0.20x0.25
    ./b2p2 run b2p2_control evaluate_climber --simulator graph --grid --jobs 2
    ./b2p2 run b2p2_control evaluate_climber --simulator graph --grid --jobs 2 --policy hand
    ./b2p2 run b2p2_control evaluate_climber --simulator graph --domain-random 60 --descend

The grid uses the PHYSICAL reading of Fig. 5.21: runs 15-30 cm x rises 10-25 cm (the
thesis's header reads the other way, which would put 10 cm treads under the robot).
--simulator graph runs every stair through the real node graph: one whole sim-mode
system per stair (simulator, drivers, tension servo, stair climber, recorder, mission
judge; b2p2_control.graph_evaluation), --jobs of them side by side, each in its own DDS
domain; bags and verdicts under --runs-dir. This is the evaluation the climbing figures
come from. --simulator pybullet runs the node's ClimberCore in process on the same
simulated sensors (a development harness); quasi-static is the default (fastest).
--descend starts the robot on each stair's top landing facing down (as a stair YAML with
``start: top`` does) and engages the climber to go down; the controller is then the descent
posture: --policy hand (30 deg below the chassis line) or network (--weights, default the
shipped b2p2_control/config/descent_weights.yaml). The quasi-static simulator goes down
at the descent speed (0.15 m/s, training.DESCENT_SIM).

    ./b2p2 run b2p2_control evaluate_climber --descend --grid --policy hand
    ./b2p2 run b2p2_control evaluate_climber --descend --simulator graph --grid --jobs 2
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

from ament_index_python.packages import get_package_prefix

from b2p2_control.graph_evaluation import evaluate_graph, header, parse_parameters, row, summary
from b2p2_control.node_runtime import without_ros_args
from b2p2_control.parameters import load_table
from b2p2_core.climbing.artifact import default_descent_weights_path, default_weights_path, load_weights
from b2p2_core.climbing.evaluation import evaluate, grid_layout, grid_table
from b2p2_core.climbing.network import NetworkPolicy, descent_hand_policy, hand_policy
from b2p2_core.climbing.plots import draw_climb
from b2p2_core.climbing.pybullet_eval import run_stair
from b2p2_core.climbing.simulator import SimConfig
from b2p2_core.climbing.stairsets import domain_stairs, random_stairs, thesis_grid
from b2p2_core.climbing.training import DESCENT_SIM
from b2p2_core.stairs import parse_stair_spec


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="evaluate_climber", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--weights", default=None, help="weights artifact (default: b2p2_control/config/climber_weights.yaml; "
                                                   "with --descend, b2p2_control/config/descent_weights.yaml)")
    p.add_argument("--policy", choices=("network", "hand"), default="network",
                   help="the trained network (default) or the hand-written sanity policy")
    p.add_argument("--stair", action="append", default=[], help="stair name, YAML file or NxRISExRUN (repeatable)")
    p.add_argument("--grid", action="store_true", help="the 4 x 4 grid of Fig. 5.21 (physical reading)")
    p.add_argument("--grid-steps", type=int, default=6, help="steps per grid stair (default 6)")
    p.add_argument("--random", type=int, default=0, help="N random stairs (rise 0.10-0.22, run 0.22-0.32, 5-12 steps, jitter)")
    p.add_argument("--domain-random", type=int, default=0, metavar="N",
                   help="N random stairs of the grid's domain and beyond (rise 0.10-0.25, run 0.15-0.32, 4-10 "
                        "jittered steps, a landing on 30 %% of them)")
    p.add_argument("--seed", type=int, default=12345, help="seed of the random stairs and of the sensor noise")
    p.add_argument("--no-noise", action="store_true", help="perfect sensors")
    p.add_argument("--simulator", choices=("quasi-static", "pybullet", "graph"), default="quasi-static")
    p.add_argument("--timeout", type=float, default=150.0, help="pybullet, graph: simulated seconds per stair")
    p.add_argument("--jobs", type=int, default=1, help="graph: systems side by side (default 1)")
    p.add_argument("--rtf", type=float, default=0.0,
                   help="graph: the simulator's real-time factor bound (default 0: as fast as the lockstep "
                        "with the control stack allows)")
    p.add_argument("--runs-dir", default=None,
                   help="graph: where each stair's run goes (default: bags/evaluate_<UTC stamp>)")
    p.add_argument("--domain", type=int, default=None,
                   help="graph: DDS domain of the first job (the next jobs take the next ones; default: "
                        "ROS_DOMAIN_ID + 1, else 60)")
    p.add_argument("--open", action="store_true", help="pybullet, graph: stairs without the stairwell's walls")
    p.add_argument("--start-yaw-deg", type=float, default=0.0,
                   help="pybullet, graph: the robot starts turned by this much off the stair's axis")
    p.add_argument("--start-y", type=float, default=0.0, help="pybullet, graph: the robot starts this far (m) "
                                                              "to the left of the stair's axis")
    p.add_argument("--climber-param", action="append", default=[], metavar="NAME=VALUE",
                   help="graph: a stair_climber parameter for these runs (e.g. heading_roll_gain=0.0; repeatable)")
    p.add_argument("--descend", action="store_true",
                   help="go down every stair from its top landing (as start: top in a stair YAML)")
    p.add_argument("--picture", default=None, help="PNG of the climb on the first stair")
    p.add_argument("--max-inclination-deg", type=float, default=65.0,
                   help="the climber's tip-over margin (the stair_climber node's max_inclination_deg, default 65): "
                        "beyond it the climber disengages and the robot stops; 0 = no safety layer")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    raw = list(sys.argv[1:] if argv is None else argv)
    try:
        raw = without_ros_args(["evaluate_climber", *raw])
    except ImportError:  # pragma: no cover
        pass
    args = build_parser().parse_args(raw)

    try:
        w, spec, doc = load_weights(default_weights_path() if args.descend or not args.weights else args.weights)
        if args.descend and args.policy == "network":
            dpath = args.weights or default_descent_weights_path()
            dw, dspec, ddoc = load_weights(dpath)
    except (OSError, ValueError) as exc:
        print(f"evaluate_climber: cannot load weights: {exc}", file=sys.stderr)
        return 2
    if args.descend:
        # the descent posture; the climbing weights are the node's, unused going down
        if args.policy == "hand":
            policy, label, descent_posture = descent_hand_policy, "hand-written descent posture", None
        else:
            policy = descent_posture = NetworkPolicy(dw[None, :], dspec)
            label = f"{ddoc.get('name')} {ddoc.get('version')} ({dpath})"
    elif args.policy == "hand":
        policy, label, descent_posture = hand_policy, "hand-written policy", None
    else:
        policy, descent_posture = NetworkPolicy(w[None, :], spec), None
        label = f"{doc.get('name')} {doc.get('version')} ({args.weights or default_weights_path()})"
    sets = []
    if args.stair:
        sets.append(("stairs", [parse_stair_spec(s) for s in args.stair]))
    if args.grid:
        sets.append(("grid", thesis_grid(args.grid_steps)))
    if args.random:
        sets.append(("random", random_stairs(args.random, args.seed)))
    if args.domain_random:
        sets.append(("domain", domain_stairs(args.domain_random, args.seed)))
    if not sets:
        sets.append(("stairs", [parse_stair_spec("thesis_real")]))
    if args.descend:
        sets = [(kind, [replace(st, start="top") for st in stairs]) for kind, stairs in sets]
    if args.simulator == "quasi-static" and not args.descend and any(st.start == "top" for _, s in sets for st in s):
        print("evaluate_climber: a stair that starts the robot at its top is gone down: add --descend",
              file=sys.stderr)
        return 2
    if args.simulator == "graph":
        return _graph(args, sets, label)
    if args.simulator == "pybullet":
        if args.policy != "network" and not args.descend:
            print("evaluate_climber: --simulator pybullet runs the network (the node's logic)", file=sys.stderr)
            return 2

        print(f"controller: {label}; simulator: pybullet (b2p2_core.sim, in process, node logic at 20 Hz)")
        for kind, stairs in sets:
            print(f"\n== {kind} (pybullet) ==")
            ok = tips = 0
            for st in stairs:
                o = run_stair(w, spec, st, timeout=args.timeout, seed=args.seed, walls=not args.open,
                              start_y=args.start_y, start_yaw=math.radians(args.start_yaw_deg),
                              max_inclination=math.radians(args.max_inclination_deg or 180.0),
                              descent_posture=descent_posture)
                ok += o.success
                tips += o.tipped
                print(f"{(st.name or 'stair')[:32]:<32} {o.n_steps:>5} {o.steps_climbed:>7} "
                      f"{'OK' if o.success else 'TIPPED' if o.tipped else 'ABORTED' if 'margin' in o.reason else 'NOK':>8} "
                      f"{math.degrees(o.max_inclination):>7.1f}° {o.time:>6.1f}s  {o.reason}", flush=True)
            print(f"success {ok}/{len(stairs)} ({100 * ok / len(stairs):.1f} %), tip-overs {tips}")
        return 0
    noise = None if args.no_noise else args.seed
    print(f"controller: {label}; simulator: quasi-static")
    first = True
    for kind, stairs in sets:
        cfg = replace(DESCENT_SIM if args.descend else SimConfig(),
                      abort_inclination=math.radians(args.max_inclination_deg) if args.max_inclination_deg > 0 else None)
        ev = evaluate(policy, stairs, cfg=cfg, noise_seed=noise, record=bool(args.picture) and first,
                      descend=args.descend)
        print(f"\n== {kind} ==")
        print(ev.table() if kind != "random" or len(stairs) <= 30 else ev.table().splitlines()[-1])
        if kind == "grid":
            print("\nFig. 5.21 layout (physical reading: runs 15-30 cm x rises 10-25 cm)\n" + grid_table(ev))
        if args.picture and first:
            draw_climb(stairs[0], ev.result.trace, 0, args.picture, title=f"{stairs[0].name}: {label}")
            print(f"picture: {args.picture}")
        first = False
    return 0


class _Progress:
    """Prints each run's row as it ends (in any order with --jobs > 1) with the count so far."""

    def __init__(self, total: int, row) -> None:
        self.total, self.done, self.row = total, 0, row

    def __call__(self, index: int, run) -> None:
        self.done += 1
        print(f"{self.row(run)}   [{self.done}/{self.total}]", flush=True)


def _graph(args: argparse.Namespace, sets: list, label: str) -> int:
    """--simulator graph: every stair through a whole system (b2p2_control.graph_evaluation)."""
    bringup = [str(Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bringup")]
    try:
        climber = parse_parameters(args.climber_param)
    except ValueError as exc:
        print(f"evaluate_climber: {exc}", file=sys.stderr)
        return 2
    # --policy and --weights are the stair_climber's policy and weights_file (going down: its
    # descent_policy and descent_weights_file)
    policy_key, weights_key = ("descent_policy", "descent_weights_file") if args.descend else ("policy", "weights_file")
    if args.policy != load_table("b2p2_control", "stair_climber")[policy_key][0]:  # not the node's default
        climber.setdefault(policy_key, args.policy)
    if args.weights:
        climber.setdefault(weights_key, str(Path(args.weights).resolve()))
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    out = Path(args.runs_dir or Path(os.environ.get("B2P2_BAGS", "bags")) / f"evaluate_{stamp}").resolve()
    env_domain = os.environ.get("ROS_DOMAIN_ID", "")
    first = args.domain if args.domain is not None else (int(env_domain) + 1 if env_domain.isdigit() else 60)
    if not 0 <= first or first + args.jobs - 1 > 101:
        print("evaluate_climber: --domain and --jobs must keep the domains within 0-101", file=sys.stderr)
        return 2
    print(f"controller: stair_climber node ({label}); simulator: graph (the node graph of ./b2p2 sim, "
          f"rtf {args.rtf:g}, {args.jobs} job(s), domains {first}-{first + args.jobs - 1}, "
          f"{'open stairs' if args.open else 'stairwells'}"
          f"{'; stair_climber ' + str(climber) if climber else ''}); runs in {out}")
    t_all = time.monotonic()
    for kind, stairs in sets:
        print(f"\n== {kind} (graph) ==\n{header()}", flush=True)
        t0 = time.monotonic()
        on_done = _Progress(len(stairs), row)
        try:
            runs = evaluate_graph(bringup, stairs, out / kind, jobs=args.jobs, rtf=args.rtf, timeout=args.timeout,
                                  seed=args.seed, walls=not args.open, first_domain=first, on_done=on_done,
                                  start=(args.start_y, math.radians(args.start_yaw_deg)), climber=climber)
        except KeyboardInterrupt:
            print("evaluate_climber: interrupted; the running systems were stopped", file=sys.stderr)
            return 130
        print(summary(runs, time.monotonic() - t0))
        if kind == "grid":
            print("\nFig. 5.21 layout (physical reading: runs 15-30 cm x rises 10-25 cm)\n"
                  + grid_layout({(r.stair.steps[0].run, r.stair.steps[0].rise): r.success for r in runs}))
    print(f"\nwall time {time.monotonic() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
