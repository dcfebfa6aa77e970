"""bag: inspect, analyse and repair rosbag2 MCAP bags (no ROS graph needed).

  bag info BAG [--json]                 what `ros2 bag info` shows (+ latched topics, lost counts)
  bag analyze BAG [-o DIR] [--no-plots] climb analysis: JSON report + PNG plots
  bag repair BAG [--no-backup]          rebuild a bag torn by SIGKILL (readable to its last chunk)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from b2p2_control.node_runtime import without_ros_args
from b2p2_core.bag.analysis import AnalysisConfig, analyze, write_report
from b2p2_core.bag.info import bag_info, format_info
from b2p2_core.bag.plots import write_plots
from b2p2_core.bag.repair import repair_bag


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="bag", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    i = sub.add_parser("info", help="bag summary")
    i.add_argument("bag")
    i.add_argument("--json", action="store_true", help="print JSON instead of text")
    a = sub.add_parser("analyze", help="climb analysis (JSON report, PNG plots)")
    a.add_argument("bag")
    a.add_argument("-o", "--output", default="", help="output directory (default BAG/analysis)")
    a.add_argument("--no-plots", action="store_true")
    a.add_argument("--series", action="store_true", help="include the plotted series in the JSON")
    a.add_argument("--mt-rate-threshold", type=float, default=None, help="deg/s, mass-transfer core rate")
    a.add_argument("--mt-min-drop", type=float, default=None, help="deg, smallest mass transfer")
    a.add_argument("--smooth-window", type=float, default=None, help="s, Savitzky-Golay window")
    a.add_argument("--no-zmp", action="store_true", help="skip the ZMP (CoG only)")
    r = sub.add_parser("repair", help="rebuild torn files and metadata.yaml")
    r.add_argument("bag")
    r.add_argument("--no-backup", action="store_true", help="do not keep the torn file as <file>.torn")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    try:
        raw = without_ros_args(sys.argv if argv is None else ["bag", *argv])
    except ImportError:
        raw = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(raw)
    try:
        if args.command == "info":
            info = bag_info(args.bag)
            print(json.dumps(info, indent=2) if args.json else format_info(info))
        elif args.command == "repair":
            rep = repair_bag(args.bag, keep_original=not args.no_backup)
            for f in rep.files:
                state = "complete" if f.was_complete else (
                    f"repaired: {f.messages_recovered} messages recovered, {f.bytes_dropped} torn bytes dropped")
                print(f"{f.path}: {state}")
            print(f"metadata.yaml rewritten: {rep.message_count} messages")
        elif args.command == "analyze":
            cfg = AnalysisConfig(zmp=not args.no_zmp)
            for key in ("mt_rate_threshold", "mt_min_drop", "smooth_window"):
                if getattr(args, key) is not None:
                    setattr(cfg, key, getattr(args, key))
            report = analyze(args.bag, cfg)
            bag = Path(args.bag)
            out = Path(args.output) if args.output else (bag if bag.is_dir() else bag.parent) / "analysis"
            out.mkdir(parents=True, exist_ok=True)
            write_report(report, out / "report.json", with_series=args.series)
            made = [] if args.no_plots else write_plots(report, out)
            print(f"steps climbed: {report['steps_climbed']['value']} ({report['steps_climbed']['source']})")
            for k, mt in enumerate(report["mass_transfers"]):
                print(f"MT{k + 1}: {mt['start']:.2f}-{mt['end']:.2f} s  max β {mt['max_inclination']:.1f}°  "
                      f"max |β̇| {mt['max_rate']:.2f}°/s  mean |β̇| {mt['mean_rate']:.2f}°/s  "
                      f"mean β̈ {mt['mean_acceleration']:.2f}°/s²  max |β̈| {mt['max_acceleration']:.1f}°/s²")
            if "steps_descended" in report:
                print(f"steps descended: {report['steps_descended']['value']} ({report['steps_descended']['source']})")
            for k, dt in enumerate(report.get("descent_transfers", [])):
                margin = (f"  stability margin min {dt['min_stability_margin']:.3f} m"
                          if "min_stability_margin" in dt else "")
                print(f"DT{k + 1}: {dt['start']:.2f}-{dt['end']:.2f} s  min β {dt['min_inclination']:.1f}°  "
                      f"max |β̇| {dt['max_rate']:.2f}°/s  mean |β̇| {dt['mean_rate']:.2f}°/s  "
                      f"max |β̈| {dt['max_acceleration']:.1f}°/s²{margin}")
            for ph in report["phases"]:
                print(f"{ph['name']}: {ph['start']:.2f}-{ph['end']:.2f} s ({ph['source']})")
            print(f"tension-limit violations: {report['tension']['total_violations']}")
            print(f"report: {out / 'report.json'}" + "".join(f"\nplot: {p}" for p in made))
    except (FileNotFoundError, FileExistsError, ValueError, OSError) as exc:
        print(f"bag {args.command}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
