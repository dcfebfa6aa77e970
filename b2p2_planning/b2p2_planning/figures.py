"""Pictures of pavings, components and deformation sequences (matplotlib, Agg backend)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from b2p2_core.planning.envelopes import compile_model
from b2p2_core.planning.graph import BoxGraph
from b2p2_core.planning.model import VgstvConfig, convex_hull_order, wheel_positions
from b2p2_core.planning.paving import Paving
from b2p2_core.planning.planner import PlanResult
from b2p2_core.plotting import pyplot


def _rectangles(lo: np.ndarray, hi: np.ndarray, i: int, j: int, **style):
    """One PolyCollection of the boxes' projections on joints (i, j): their corners built by
    numpy (a matplotlib Rectangle per box costs about 0.2 ms; a 2-stage paving has 10^5)."""
    from matplotlib.collections import PolyCollection

    x0, x1, y0, y1 = lo[:, i], hi[:, i], lo[:, j], hi[:, j]
    verts = np.stack([np.stack([x0, y0], 1), np.stack([x1, y0], 1), np.stack([x1, y1], 1), np.stack([x0, y1], 1)], 1)
    return PolyCollection(verts, **style)


def _component_colours(g: BoxGraph, top: int = 8):
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    order = np.argsort(g.component_sizes)[::-1]
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    cols = np.array([cmap(int(r) % 10) if r < top else (0.6, 0.6, 0.6, 1.0) for r in rank])
    return cols[g.component]


def draw_projection(ax, paving: Paving, dims: tuple[int, int], graph: BoxGraph | None = None,
                    boundary: bool = True, title: str = "") -> None:
    """Boxes projected on two joints; inner boxes coloured by component, boundary boxes yellow."""
    i, j = dims
    if boundary and paving.boundary_lo.shape[0]:
        n = min(len(paving.boundary_lo), 60000)
        ax.add_collection(_rectangles(paving.boundary_lo[:n], paving.boundary_hi[:n], i, j,
                                      facecolor="#f3d250", edgecolor="none", alpha=0.5))
    lo, hi = paving.lo, paving.hi
    order = np.arange(len(lo))
    cols = "k"
    if graph is not None:
        cols = _component_colours(graph)
        size = graph.component_sizes[graph.component]
        order = np.argsort(size, kind="stable")  # small components first, the main one on top
        cols = cols[order]
    ax.add_collection(_rectangles(lo[order], hi[order], i, j, facecolor=cols, edgecolor="none"))
    cfg = paving.config
    ax.set_xlim(cfg.lower[i], cfg.upper[i])
    ax.set_ylim(cfg.lower[j], cfg.upper[j])
    ax.set_xlabel(f"q{i + 1}" + (" (rad)" if i % 2 == 0 else ""))
    ax.set_ylabel(f"q{j + 1}" + (" (rad)" if j % 2 == 0 else ""))
    ax.set_title(title, fontsize=9)


def draw_robot(ax, cfg: VgstvConfig, q: np.ndarray, radius: float, label: str = "") -> None:
    """The wheels, the links and the track (convex hull of the wheel circles) at posture q."""
    from matplotlib.patches import Circle

    w = wheel_positions(cfg, q)
    order = convex_hull_order(w)
    ang = np.linspace(0, 2 * np.pi, 48)
    circle = np.stack([np.cos(ang), np.sin(ang)], axis=1) * radius
    pts = np.concatenate([p + circle for p in w[order]])
    hull = pts[convex_hull_order(pts)]
    ax.fill(hull[:, 0], hull[:, 1], color="#dddddd", zorder=0)
    ax.plot(*np.vstack([hull, hull[:1]]).T, color="#444444", lw=1.0)
    ax.plot(w[:, 0], w[:, 1], "-", color="#1f4e9c", lw=2.5, zorder=2)
    for k, p in enumerate(w):
        ax.add_patch(Circle(p, radius, fill=False, lw=1.0, zorder=3))
        ax.text(p[0], p[1], str(k + 1), ha="center", va="center", fontsize=7, zorder=4)
    ax.set_aspect("equal")
    ax.set_title(label, fontsize=8)
    ax.axis("off")


def frame_positions(res: PlanResult, frames: int) -> list[np.ndarray]:
    """Postures of the frames: one at the middle waypoint of every run of waypoints with the same
    envelope (so a short passage such as H124 in Fig. 4.24 is drawn), the others evenly spaced in
    arc length, first and last included, in path order."""
    P = res.points
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    env = list(res.envelopes) if len(res.envelopes) == len(P) else [""] * len(P)
    runs, i = [], 0
    while i < len(P):
        j = i
        while j + 1 < len(P) and env[j + 1] == env[i]:
            j += 1
        runs.append((i + j) // 2)
        i = j + 1
    keys = {0, len(P) - 1, *runs}  # waypoint indices
    picks: list[tuple[float, np.ndarray]] = [(float(s[k]), P[k]) for k in sorted(keys)]
    spare = max(frames - len(picks), 0)
    for t in np.linspace(0.0, s[-1], spare + 2)[1:-1]:
        k = min(int(np.searchsorted(s, t, side="right")) - 1, len(P) - 2)
        u = (t - s[k]) / max(seg[k], 1e-12)
        picks.append((float(t), P[k] + u * (P[k + 1] - P[k])))
    picks.sort(key=lambda x: x[0])
    return [q for _t, q in picks]


def deformation_frames(path: Path, cfg: VgstvConfig, res: PlanResult, title: str, frames: int = 8,
                       radius: float = 2.0) -> list[str]:
    """Frames of the robot along a planned path (like Fig. 4.23-4.24), see :func:`frame_positions`;
    each labelled with its number, the envelope of its posture (strict convex hull of the wheel
    centres) and its perimeter. Returns the envelope names of the frames."""
    plt = pyplot()
    qs = frame_positions(res, frames)
    cols = min(len(qs), 4)
    rows = math.ceil(len(qs) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 2.6 * rows), squeeze=False)

    model = compile_model(cfg.n_wheels)
    names = []
    for k, (ax, q) in enumerate(zip(np.ravel(axes), qs)):
        w = wheel_positions(cfg, q)
        order = tuple(convex_hull_order(w))
        name = next((e.name for e in model.envelopes if e.order == order), "flat")
        names.append(name)
        draw_robot(ax, cfg, q, radius, f"{k + 1}. {name}  L={_perimeter(w, order):.2f}")
    for ax in np.ravel(axes)[len(qs):]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return names


def _perimeter(w: np.ndarray, order) -> float:
    return float(sum(np.hypot(*(w[order[(i + 1) % len(order)]] - w[order[i]])) for i in range(len(order))))
