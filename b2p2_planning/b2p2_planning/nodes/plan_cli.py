"""plan_cli: pave, plan and draw guaranteed deformations of n-stage VGSTVs (no ROS needed).

  plan_cli figures --out DIR      the thesis examples as PNGs: Fig. 4.21 (1-stage pavings and
                                  components), the 2-stage paving projected on each stage, the
                                  deformations H123 -> H1234 (Fig. 4.23) and H1234 -> H124 -> H1243
                                  (Fig. 4.24), B2P2's (θ, l) paving with a planned path
  plan_cli pave --robot NAME      compute (and cache) a paving, with a progress bar
  plan_cli plan --robot NAME --start a,b --goal c,d [--smooth] [--png out.png]
                                  plan a path (joint values of the configuration) and print it
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from b2p2_control.node_runtime import without_ros_args
from b2p2_core.planning.budget import DEFAULT_MAX_BOXES, PavingTooLarge
from b2p2_core.planning.configs import load_robot_configs
from b2p2_core.planning.paving import cached_pave
from b2p2_core.planning.planner import Planner
from b2p2_core.plotting import pyplot
from b2p2_core.robot import load_robot
from b2p2_core.tension import tensioned_elongation
from b2p2_planning.figures import deformation_frames, draw_projection


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="plan_cli", description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robots-file", default="", help="robots YAML ('' = b2p2_planning/config/robots.yaml)")
    p.add_argument("--cache-dir", default="", help="paving cache ('' = ~/.cache/b2p2/planning)")
    p.add_argument("--max-boxes", type=int, default=DEFAULT_MAX_BOXES,
                   help="budget of a paving computed here: boxes it may evaluate (the planner's max_paving_boxes)")
    p.add_argument("--max-seconds", type=float, default=math.inf,
                   help="budget of a paving computed here: s (the planner's max_paving_seconds; default none)")
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("figures", help="draw the thesis examples")
    f.add_argument("--out", default="planning_figures", help="output directory")
    f.add_argument("--eps-2stage", type=float, default=1 / 64, help="precision of the 2-stage paving (1/64)")
    pv = sub.add_parser("pave", help="compute and cache a paving")
    pv.add_argument("--robot", required=True)
    pv.add_argument("--method", choices=["sivia", "contractors"], default="sivia",
                    help="sivia: union SIVIA (Algorithm 2, default); contractors: per-envelope Algorithm 3 "
                         "with forward-backward contractors, merged")
    pv.add_argument("--epsilon", type=float, default=0.0, help="0 = the configuration's default")
    pl = sub.add_parser("plan", help="plan a path")
    pl.add_argument("--robot", required=True)
    pl.add_argument("--method", choices=["sivia", "contractors"], default="sivia",
                    help="sivia: union SIVIA (Algorithm 2, default); contractors: per-envelope Algorithm 3 "
                         "with forward-backward contractors, merged")
    pl.add_argument("--epsilon", type=float, default=0.0)
    pl.add_argument("--start", required=True, help="comma-separated joint values")
    pl.add_argument("--goal", required=True)
    pl.add_argument("--algorithm", choices=["astar", "dijkstra"], default="astar")
    pl.add_argument("--smooth", action="store_true")
    pl.add_argument("--png", default="", help="draw the deformation frames into this PNG")
    return p.parse_args(_joined_postures(argv))


def _joined_postures(argv: list[str]) -> list[str]:
    """``--start -1.2,0.16`` as ``--start=-1.2,0.16``: argparse takes a value that starts with
    '-' (and is not a bare number) for an option."""
    out: list[str] = []
    it = iter(argv)
    for a in it:
        if a in ("--start", "--goal"):
            value = next(it, None)
            out.append(a if value is None else f"{a}={value}")
        else:
            out.append(a)
    return out


def _named(args, name: str):
    named = load_robot_configs(args.robots_file or None)
    if name not in named:
        raise SystemExit(f"unknown robot {name!r}; known: {', '.join(sorted(named))}")
    return named[name]


def _planner(args, cfg, eps, progress=True):
    pl = Planner(cached_pave(cfg, eps, directory=args.cache_dir or None, progress=progress,
                             method=getattr(args, "method", "sivia"), max_boxes=args.max_boxes,
                             max_seconds=args.max_seconds))
    pl.config = cfg
    return pl


def cmd_pave(args) -> int:
    cfg, eps = _named(args, args.robot)
    pl = _planner(args, cfg, args.epsilon or eps)
    st = pl.paving.stats
    print(f"{args.robot}: {pl.paving.size} inner boxes, {st.get('boundary')} boundary, {pl.graph.n_components} "
          f"components (largest {int(pl.graph.component_sizes.max()) if pl.graph.n else 0}); "
          f"{st.get('seconds', 0):.2f} s, cached={st.get('cached')}")
    return 0


def cmd_plan(args) -> int:
    cfg, eps = _named(args, args.robot)
    try:
        s = cfg.from_joint([float(v) for v in args.start.split(",")])
        g = cfg.from_joint([float(v) for v in args.goal.split(",")])
    except ValueError as exc:
        raise SystemExit(f"plan_cli: --start / --goal: {exc}") from None
    pl = _planner(args, cfg, args.epsilon or eps)
    res = pl.plan(s, g, args.algorithm, smooth=args.smooth)
    print(f"{res.code.name}: {res.message}")
    if not res.ok:
        return 1
    joints = cfg.to_joint(res.points)
    print("  " + "  ".join(f"{n:>16s}" for n in cfg.names) + "  envelope")
    for q, e in zip(joints, res.envelopes):
        print("  " + "  ".join(f"{v:16.6f}" for v in q) + f"  {e}")
    if args.png:
        radius = 0.06 if cfg.name == "b2p2" else 0.1 * cfg.base_length
        deformation_frames(Path(args.png), cfg, res, f"{args.robot}: {res.envelopes[0]} -> {res.envelopes[-1]}",
                           radius=radius)
        print(f"wrote {args.png}")
    return 0


def _pick(pl, envelope: str, rng, component: int):
    """A box of the component whose only possible envelope is ``envelope`` (its centre)."""
    names = list(pl.paving.envelope_names)
    h = names.index(envelope)
    inc = pl.graph.component == component
    only = pl.paving.possible[:, h] & (pl.paving.possible.sum(axis=1) == 1) & inc
    idx = np.flatnonzero(only)
    if not idx.size:  # no box of that envelope alone: any box where it is the hull at the centre
        cand = np.flatnonzero(pl.paving.possible[:, h] & inc)
        idx = np.array([i for i in cand if pl.envelopes_at(pl.graph.centre[i])[0] == envelope], dtype=int)
    if not idx.size:
        return None
    return pl.graph.centre[rng.choice(idx)]


def _component_with(pl, a: str, b: str) -> int:
    """The largest component holding boxes of both envelopes."""
    names = list(pl.paving.envelope_names)
    ha, hb = names.index(a), names.index(b)
    best, size = int(np.argmax(pl.graph.component_sizes)), -1
    for c in np.argsort(pl.graph.component_sizes)[::-1][:50]:
        inc = pl.graph.component == c
        if pl.paving.possible[inc, ha].any() and pl.paving.possible[inc, hb].any():
            if pl.graph.component_sizes[c] > size:
                best, size = int(c), int(pl.graph.component_sizes[c])
    return best


def cmd_figures(args) -> int:
    plt = pyplot()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # Fig. 4.21
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, name in zip(axes, ("thesis_1stage", "thesis_1stage_joined")):
        cfg, eps = _named(args, name)
        pl = _planner(args, cfg, eps)
        draw_projection(ax, pl.paving, (0, 1), pl.graph,
                        title=f"{name}: q2 in [{cfg.lower[1]:g}, {cfg.upper[1]:g}], B = {cfg.base_length:g}, "
                              f"{pl.graph.n_components} component(s)")
    fig.suptitle("Fig. 4.21: 1-stage robot, L in [49, 50] (inner boxes by component, boundary yellow)")
    fig.tight_layout()
    fig.savefig(out / "fig_4_21_one_stage.png", dpi=110)
    plt.close(fig)
    print(f"wrote {out / 'fig_4_21_one_stage.png'}")
    # 2-stage projections
    cfg, _eps = _named(args, "thesis_2stage")
    pl = _planner(args, cfg, args.eps_2stage)
    main = int(np.argmax(pl.graph.component_sizes))
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    draw_projection(axes[0], pl.paving, (0, 1), pl.graph, boundary=False, title="stage 1 (q1, q2)")
    draw_projection(axes[1], pl.paving, (2, 3), pl.graph, boundary=False, title="stage 2 (q3, q4)")
    fig.suptitle(f"2-stage robot (§4.5), B = {cfg.base_length:g}, L in [59, 62]: {pl.paving.size} inner boxes, "
                 f"main component {int(pl.graph.component_sizes[main])}")
    fig.tight_layout()
    fig.savefig(out / "two_stage_projections.png", dpi=110)
    plt.close(fig)
    print(f"wrote {out / 'two_stage_projections.png'}")
    rng = np.random.default_rng(4)
    # the title names the envelope sequence of the path; every envelope of it has a labelled frame
    for fname, a, b, title in (("fig_4_23_H123_to_H1234.png", "H123", "H1234", "Fig. 4.23"),
                               ("fig_4_24_H1234_to_H1243.png", "H1234", "H1243", "Fig. 4.24")):
        best = None
        comp = _component_with(pl, a, b)
        for _ in range(30):
            s, g = _pick(pl, a, rng, comp), _pick(pl, b, rng, comp)
            if s is None or g is None:
                break
            res = pl.plan(s, g, "astar", smooth=True)
            if res.ok and (b != "H1243" or "H124" in res.envelopes):
                best = res
                break
            best = best or (res if res.ok else None)
        if best is None:
            print(f"no {a} -> {b} pair in one component at this precision")
            continue
        labels = deformation_frames(out / fname, cfg, best,
                                    f"{title}: " + " -> ".join(dict.fromkeys(best.envelopes)), frames=8, radius=1.5)
        print(f"wrote {out / fname}  ({' -> '.join(dict.fromkeys(best.envelopes))}; frames: {', '.join(labels)})")
    # B2P2 (θ, l)
    cfg, eps = _named(args, "b2p2")
    pl = _planner(args, cfg, eps)
    r = load_robot()
    s = cfg.from_joint([-1.2, float(tensioned_elongation(r, -1.2))])
    g = cfg.from_joint([1.2, float(tensioned_elongation(r, 1.2))])
    res = pl.plan(s, g, smooth=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    draw_projection(ax, pl.paving, (0, 1), pl.graph, title="B2P2: q1 = θ, q2 = L2 + l (m); tensioned law dashed")
    th = np.linspace(cfg.lower[0], cfg.upper[0], 200)
    ax.plot(th, r.axle_2_3_min + tensioned_elongation(r, th), "k--", lw=1)
    if res.ok:
        ax.plot(res.points[:, 0], res.points[:, 1], "r.-", lw=1.5, label="guaranteed path (smoothed)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "b2p2_theta_l.png", dpi=110)
    plt.close(fig)
    print(f"wrote {out / 'b2p2_theta_l.png'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    raw = list(sys.argv[1:] if argv is None else argv)
    try:
        raw = without_ros_args(["plan_cli", *raw])
    except ImportError:
        pass
    args = parse_args(raw)
    try:
        return {"figures": cmd_figures, "pave": cmd_pave, "plan": cmd_plan}[args.cmd](args)
    except PavingTooLarge as exc:
        print(f"plan_cli: {exc} (or raise --max-boxes / --max-seconds)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("plan_cli: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
