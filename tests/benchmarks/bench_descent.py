"""Stair-descent benchmark through the node graph: the grid and random stairs, from their top.

    ./b2p2 bench descent                            # grid + 60 domain stairs x 3 seeds, 2 jobs, 1 burner
    ./b2p2 bench descent --domain 20 --seeds 1 --burn 0
    ./b2p2 bench descent --policy network          # the trained descent network (default: the node's)

Every stair starts the robot on its top landing facing down (``evaluate_climber --simulator
graph --descend``: the whole sim-mode system per stair, climb_mission's mission ``down``
judging from ground truth). Figures printed:
- the thesis grid of Fig. 5.21 (physical reading, 6 steps each): bottoms reached out of 16;
- per seed, ``--domain`` random stairs of the grid's domain (rises 0.10-0.25 m, runs
  0.15-0.32 m, jitter, landings on 30 %): bottoms reached (target >= 95 %, median of 3
  seeds), tip-overs (target 0), stops by the safety layer (stopped upright);
- the peak nose-down inclination and the peak pitch rate (bag analysis of every run), median
  and worst;
- wall time, and the load the runs had beside them (``--burn K`` processes spinning a core).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from burn import Burners


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--domain", type=int, default=60, help="random stairs of the grid's domain per seed")
    ap.add_argument("--seeds", default="1,2,3", help="seeds of the random stairs (comma-separated)")
    ap.add_argument("--no-grid", action="store_true", help="skip the thesis grid")
    ap.add_argument("--jobs", type=int, default=2, help="node graphs side by side (default 2)")
    ap.add_argument("--burn", type=int, default=1, metavar="K", help="background processes each spinning a core")
    ap.add_argument("--runs-dir", default=None, help="where the runs go (default: a fresh temporary directory)")
    ap.add_argument("--json", default=None, help="write the figures here too")
    ap.add_argument("--policy", choices=("hand", "network"), default=None,
                    help="the stair_climber's descent_policy (default: the node's default)")
    args = ap.parse_args()
    if args.burn < 0 or args.jobs < 1:
        ap.error("--burn must be >= 0 and --jobs >= 1")
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        ap.error("--seeds is a comma-separated list of integers")
    try:
        with Burners(args.burn) as burn:
            figures = run(args, seeds)
    except KeyboardInterrupt:  # the burners and the running node graphs are stopped on the way out
        print("bench descent: interrupted", flush=True)
        return 130
    figures["load"] = burn.report().summary()
    print(f"load during the bench: {figures['load']}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2), encoding="utf-8")
    return 0


def run(args: argparse.Namespace, seeds: list[int]) -> dict:
    from ament_index_python.packages import get_package_prefix

    from b2p2_control.graph_evaluation import evaluate_graph, header, row, summary
    from b2p2_core.climbing.stairsets import domain_stairs, thesis_grid

    bringup = [str(Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bringup")]
    root = Path(args.runs_dir or tempfile.mkdtemp(prefix="b2p2_bench_descent_")).resolve()
    first = int(os.environ.get("ROS_DOMAIN_ID", "59")) + 1
    sets = [] if args.no_grid else [("grid", thesis_grid())]
    sets += [(f"domain seed {s}", domain_stairs(args.domain, seed=s)) for s in seeds]
    climber = {} if args.policy is None else {"descent_policy": args.policy}
    print(f"descent through the node graph: {args.jobs} job(s), {args.burn} burner(s), descent policy "
          f"{args.policy or 'the node default'}, runs in {root}", flush=True)
    out: dict = {"sets": [], "descent_policy": args.policy or "node default"}
    t_all = time.perf_counter()
    for kind, stairs in sets:
        stairs = [replace(st, start="top") for st in stairs]
        print(f"\n== {kind}: {len(stairs)} stairs from their top ==\n{header()}", flush=True)
        done = [0]

        def progress(_: int, r, n: int = len(stairs)) -> None:
            done[0] += 1
            print(f"{row(r)}   [{done[0]}/{n}]", flush=True)

        t0 = time.perf_counter()
        runs = evaluate_graph(bringup, stairs, root / kind.replace(" ", "_"), jobs=args.jobs, first_domain=first,
                              on_done=progress, climber=climber)
        wall = time.perf_counter() - t0
        print(summary(runs, wall), flush=True)
        nose = [-r.max_pitch_deg for r in runs if r.max_pitch_deg == r.max_pitch_deg]
        rate = [r.max_rate_deg for r in runs if r.max_rate_deg == r.max_rate_deg]
        fig = {"set": kind, "n": len(runs), "success": sum(r.success for r in runs),
               "tipped": sum(r.tipped for r in runs), "aborted": sum(r.outcome == "fault" for r in runs),
               "nose_down_median_deg": statistics.median(nose) if nose else None,
               "nose_down_worst_deg": max(nose) if nose else None,
               "pitch_rate_median_deg_s": statistics.median(rate) if rate else None,
               "pitch_rate_worst_deg_s": max(rate) if rate else None, "wall_s": round(wall, 1),
               "failures": [f"{r.stair.name}: {r.result} {r.reason}" for r in runs if not r.success]}
        if nose and rate:
            print(f"peak nose-down inclination median {fig['nose_down_median_deg']:.1f} deg (worst "
                  f"{fig['nose_down_worst_deg']:.1f}), peak pitch rate median {fig['pitch_rate_median_deg_s']:.0f} "
                  f"deg/s (worst {fig['pitch_rate_worst_deg_s']:.0f})", flush=True)
        out["sets"].append(fig)
    domain = [f for f in out["sets"] if f["set"].startswith("domain")]
    print("\n== summary ==")
    for f in out["sets"]:
        print(f"{f['set']:<16} {f['success']:>3}/{f['n']:<3} ({100 * f['success'] / max(1, f['n']):5.1f} %)  "
              f"tip-overs {f['tipped']}  stopped upright {f['aborted']}  wall {f['wall_s']:.0f} s")
    if domain:
        rates = [100 * f["success"] / max(1, f["n"]) for f in domain]
        out["domain_median_percent"] = statistics.median(rates)
        print(f"domain: median over {len(domain)} seed(s) {out['domain_median_percent']:.1f} % (target >= 95 %), "
              f"tip-overs {sum(f['tipped'] for f in domain)} (target 0)")
    out["wall_s"] = round(time.perf_counter() - t_all, 1)
    print(f"wall time {out['wall_s']:.0f} s", file=sys.stdout, flush=True)
    return out


if __name__ == "__main__":
    raise SystemExit(main())
