"""PNG plots of an analysis report (matplotlib, Agg backend), ROS-free.

* ``inclination.png``: chassis inclination β over time with the mass transfers shaded and
  numbered (like thesis Fig. 3.12), the phases A1–A3 along the top, β̇ below.
* ``cog_zmp.png``: CoG and ZMP ahead of axle 1 over time (left) and their difference
  (right), phases shaded (like thesis Fig. 3.19).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..plotting import pyplot

_PHASE_COLOURS = {"A1": "#dbe9f6", "A2": "#e6f4e1", "A3": "#fbe3d6", "D1": "#efe3f6", "D2": "#f6efd9", "TA": "#e0e0e0"}




def _save(plt: Any, fig: Any, path: str | Path) -> Path:
    """Lay out, write (100 dpi) and close the figure; its path."""
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p, dpi=100)
    plt.close(fig)
    return p


def _phases(ax: Any, report: dict[str, Any]) -> None:
    for ph in report.get("phases", []):
        key = ph["name"][:2]
        ax.axvspan(ph["start"], ph["end"], color=_PHASE_COLOURS.get(key, "#eeeeee"), alpha=0.6, lw=0, zorder=0)
        ax.text(0.5 * (ph["start"] + ph["end"]), 1.0, key, transform=ax.get_xaxis_transform(), ha="center",
                va="bottom", fontsize=8)


def plot_inclination(report: dict[str, Any], path: str | Path, title: str = "") -> Path:
    plt = pyplot()
    ser = report["series"]
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    _phases(ax, report)
    ax.plot(ser["t"], ser["inclination"], color="k", lw=1.2, label="chassis inclination β")
    for i, mt in enumerate(report.get("mass_transfers", [])):
        for a in (ax, ax2):
            a.axvspan(mt["start"], mt["end"], color="tab:red", alpha=0.18, lw=0)
        ax.text(0.5 * (mt["start"] + mt["end"]), mt["max_inclination"], f"MT{i + 1}", ha="center", va="bottom",
                fontsize=8, color="tab:red")
    for i, dt in enumerate(report.get("descent_transfers", [])):
        for a in (ax, ax2):
            a.axvspan(dt["start"], dt["end"], color="tab:purple", alpha=0.18, lw=0)
        ax.text(0.5 * (dt["start"] + dt["end"]), dt["min_inclination"], f"DT{i + 1}", ha="center", va="top",
                fontsize=8, color="tab:purple")
    ax.set_ylabel("β (deg, nose up > 0)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"Chassis inclination — {Path(report['bag']).name}", fontsize=10, pad=14)
    ax2.plot(ser["t"], ser["rate"], color="tab:blue", lw=1.0)
    ax2.set_ylabel("β̇ (deg/s)")
    ax2.set_xlabel("time (s)")
    ax2.grid(alpha=0.3)
    return _save(plt, fig, path)


def plot_cog_zmp(report: dict[str, Any], path: str | Path, title: str = "") -> Path | None:
    cz = report["series"].get("cog_zmp")
    if not cz:
        return None
    plt = pyplot()

    t = np.asarray(cz["t"])
    cog = np.asarray(cz["cog_x"])
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    _phases(ax, report)
    ax.plot(t, cog, label="CoG", color="k", lw=1.2)
    if cz.get("zmp_x") is not None:
        zmp = np.array([np.nan if v is None else v for v in cz["zmp_x"]], dtype=float)
        ax.plot(t, zmp, label="ZMP", color="tab:orange", lw=1.0, alpha=0.9)
        _phases(ax2, report)
        ax2.plot(t, zmp - cog, color="tab:purple", lw=1.0)
        ax2.set_title(f"ZMP − CoG (mean |gap| {report.get('cog_zmp', {}).get('mean_abs_gap', float('nan')) * 100:.2f} cm)",
                      fontsize=10, pad=14)
        ax2.set_xlabel("time (s)")
        ax2.set_ylabel("m")
        ax2.grid(alpha=0.3)
    ax.set_title(title or "CoG and ZMP ahead of axle 1 (horizontal)", fontsize=10, pad=14)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("x (m)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)


def write_plots(report: dict[str, Any], out_dir: str | Path) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    made = [plot_inclination(report, out / "inclination.png")]
    cz = plot_cog_zmp(report, out / "cog_zmp.png")
    if cz is not None:
        made.append(cz)
    return made
