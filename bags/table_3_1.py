#!/usr/bin/env python3
"""Thesis Table 3.1 / Fig. 3.12 from the two last-step sample bags (tensioned vs relaxed).

Analyses bags/samples/last_step_tensioned and bags/samples/last_step_relaxed with b2p2_core.bag.analysis,
takes the last mass transfer of each (the last step of the stair) and writes
bags/table_3_1.md (the three figures per mode beside the thesis's) and
bags/table_3_1.png (chassis inclination with the mass transfer marked, tensioned left,
relaxed right, like Fig. 3.12).

    python bags/table_3_1.py            # (environment sourced: source tools/env.sh)
    python bags/table_3_1.py --runs 2   # plus two fresh pairs (a few minutes), mean [min, max]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
THESIS = {  # Table 3.1, tensioned / relaxed
    "mean_acceleration": (0.2, 0.02),  # deg/s², "accélération angulaire moyenne"
    "mean_rate": (16.2, 6.96),  # deg/s, "vitesse angulaire moyenne"
    "max_rate": (34.94, 12.54),  # deg/s, "vitesse angulaire maximale"
}
LABELS = {"mean_acceleration": "Mean angular acceleration (deg/s²)", "mean_rate": "Mean angular velocity (deg/s)",
          "max_rate": "Max angular velocity (deg/s)"}


def _servo_during(bag: Path, mt: dict) -> dict:
    """Tension-servo mode and slack over the mass transfer (checks the mode really was in force)."""
    from b2p2_core.bag.reader import BagReader, Decoder

    r = BagReader(bag)
    d = Decoder(r)
    modes, slack = [], []
    for m in r.messages(topics=[t for t in r.topics if t.endswith("front_part/state")]):
        t = (m.log_time - r.start_ns) / 1e9
        if mt["start"] <= t <= mt["end"]:
            s = d.decode(m)
            modes.append(int(s.mode))
            slack.append(float(s.slack))
    return {"relaxed_fraction": sum(1 for x in modes if x == 2) / len(modes) if modes else float("nan"),
            "mean_slack": sum(slack) / len(slack) if slack else float("nan")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tensioned", default=str(HERE / "samples" / "last_step_tensioned"))
    ap.add_argument("--relaxed", default=str(HERE / "samples" / "last_step_relaxed"))
    ap.add_argument("-o", "--output", default=str(HERE))
    ap.add_argument("--runs", type=int, default=0,
                    help="also regenerate this many extra tensioned/relaxed pairs (temporary) and average")
    a = ap.parse_args()
    import tempfile

    import numpy as np

    from b2p2_core.bag.analysis import analyze

    bags = {"tensioned": [Path(a.tensioned)], "relaxed": [Path(a.relaxed)]}
    if a.runs > 0:
        sys.path.insert(0, str(HERE))
        from make_samples import run_sample

        tmp = Path(tempfile.mkdtemp(prefix="table_3_1_"))
        for k in range(a.runs):
            for mode, name in (("tensioned", "last_step_tensioned"), ("relaxed", "last_step_relaxed")):
                out = tmp / f"run{k}"
                out.mkdir(exist_ok=True)
                print(run_sample(name, out), flush=True)
                bags[mode].append(out / name)
    reports = {"tensioned": analyze(bags["tensioned"][0]), "relaxed": analyze(bags["relaxed"][0])}
    runs: dict[str, list[dict]] = {"tensioned": [], "relaxed": []}
    for mode, paths in bags.items():
        for p in paths:
            rep = reports[mode] if p == bags[mode][0] else analyze(p)
            if not rep["mass_transfers"]:
                print(f"{mode}: no mass transfer found in {rep['bag']}", file=sys.stderr)
                return 1
            mt = dict(rep["mass_transfers"][-1])
            mt.update(_servo_during(p, mt))
            runs[mode].append(mt)
    last = {m: runs[m][0] for m in runs}

    def cell(mode: str, key: str) -> str:
        v = np.array([r[key] for r in runs[mode]])
        return f"{v.mean():.2f}" if len(v) == 1 else f"{v.mean():.2f} [{v.min():.2f}, {v.max():.2f}]"

    n = len(runs["tensioned"])
    rows = ["| | thesis tensioned | thesis relaxed | sim tensioned | sim relaxed | sim relaxed / tensioned |",
            "|---|---|---|---|---|---|"]
    for key, label in LABELS.items():
        t = float(np.mean([r[key] for r in runs["tensioned"]]))
        r_ = float(np.mean([r[key] for r in runs["relaxed"]]))
        ratio = r_ / t if abs(t) > 1e-9 else float("nan")
        rows.append(f"| {label} | {THESIS[key][0]} | {THESIS[key][1]} | {cell('tensioned', key)} | "
                    f"{cell('relaxed', key)} | {ratio:.2f} |")
    extra = ["", "| last mass transfer | sim tensioned | sim relaxed |", "|---|---|---|"]
    for key, label in (("max_inclination", "max inclination (deg)"), ("duration", "duration (s)"),
                       ("mean_abs_acceleration", "mean |β̈| (deg/s²)"), ("max_acceleration", "max |β̈| (deg/s²)"),
                       ("relaxed_fraction", "servo in relaxed mode during the MT (fraction)"),
                       ("mean_slack", "mean track slack K − perimeter during the MT (m)")):
        extra.append(f"| {label} | {cell('tensioned', key)} | {cell('relaxed', key)} |")
    text = "\n".join(["# Table 3.1 in the simulator (generated by bags/table_3_1.py)", "",
                      "Last step of the same 2 × (0.15 m × 0.28 m) stair at 0.13 m/s, chassis inclination during "
                      "the last mass transfer (analysis: b2p2_control/doc/bags.md). "
                      f"{n} run(s) per mode: mean [min, max].", "", *rows, *extra, ""])
    out = Path(a.output)
    (out / "table_3_1.md").write_text(text, encoding="utf-8")
    (out / "table_3_1.json").write_text(json.dumps({"thesis": THESIS, "sim_runs": runs}, indent=2), encoding="utf-8")
    print(text)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, mode in zip(axes, ("tensioned", "relaxed")):
        ser = reports[mode]["series"]
        mt = last[mode]
        ax.plot(ser["t"], ser["inclination"], "k", lw=1.2)
        ax.axvspan(mt["start"], mt["end"], color="tab:red", alpha=0.2, lw=0)
        ax.text(0.5 * (mt["start"] + mt["end"]), mt["max_inclination"] + 1, "MT", color="tab:red", ha="center")
        ax.set_xlim(mt["start"] - 4.0, mt["end"] + 2.0)
        ax.set_title(f"{mode}: max {mt['max_rate']:.1f} °/s, mean {mt['mean_rate']:.1f} °/s", fontsize=10)
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("chassis inclination β (deg)")
    fig.tight_layout()
    fig.savefig(out / "table_3_1.png", dpi=90)
    return 0


if __name__ == "__main__":
    sys.exit(main())
