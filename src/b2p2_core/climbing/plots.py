"""Pictures: a climb drawn as robot silhouettes on the stair, and learning curves (Fig. 5.19).

matplotlib with the non-interactive Agg backend; imported lazily by the CLIs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..plotting import pyplot
from ..stairs import Stair
from .model import PlanarRobot, axles, centre_of_gravity


def hull_outline(m: PlanarRobot, x1: float, z1: float, beta: float, theta: float, l: float, n: int = 24) -> np.ndarray:
    """(k, 2) closed outline of the track hull (three pulley circles), world plane."""
    xs, zs = axles(m, np.array(x1), np.array(z1), np.array(beta), np.array(theta), np.array(l))
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.concatenate([np.stack([xs[i] + m.r * np.cos(ang), zs[i] + m.r * np.sin(ang)], 1) for i in range(3)])
    # convex hull (monotone chain)
    p = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(points: np.ndarray) -> list:
        out: list = []
        for q in points:
            while len(out) >= 2 and np.cross(out[-1] - out[-2], q - out[-2]) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(p), half(p[::-1])
    return np.array(lower[:-1] + upper[:-1] + [lower[0]])


def draw_climb(stair: Stair, trace: Mapping[str, np.ndarray], element: int, path: str | Path,
               model: PlanarRobot | None = None, title: str = "", every: float = 0.5, dt: float = 0.05) -> Path:
    """Save a picture of one element's climb: stair, silhouettes every ``every`` s, CoG path."""
    plt = pyplot()
    m = model or PlanarRobot.from_robot()
    x1, z1, b, th, l = (np.asarray(trace[k])[:, element] for k in ("x1", "z1", "beta", "theta", "l"))
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(11, 7.5), gridspec_kw={"height_ratios": [3, 1]})
    poly = stair.polyline()
    x_lo = min(float(x1[0]) - 0.2, 0.0)
    poly = np.vstack([[x_lo, 0.0], poly[1:]]) if poly[0, 0] > x_lo else poly
    ax.fill_between(poly[:, 0], poly[:, 1], -0.05, step=None, color="0.8")
    ax.plot(poly[:, 0], poly[:, 1], "k-", lw=1)
    k_every = max(1, int(round(every / dt)))
    n = len(x1)
    idxs = list(range(0, n, k_every)) + [n - 1]
    cmap = plt.get_cmap("viridis")
    for j, i in enumerate(idxs):
        o = hull_outline(m, x1[i], z1[i], b[i], th[i], l[i])
        ax.plot(o[:, 0], o[:, 1], color=cmap(j / max(1, len(idxs) - 1)), lw=0.8, alpha=0.8)
    gx, gz = centre_of_gravity(m, x1, z1, b, th, l)
    ax.plot(gx, gz, "r-", lw=1, label="centre of gravity")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper left")
    ax.set_title(title or stair.name)
    t = np.arange(n) * dt
    ax2.plot(t, np.degrees(b), label="beta (chassis, nose up)")
    ax2.plot(t, np.degrees(th), label="theta (front part)")
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("deg")
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="upper left")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def learning_curves(curves: Mapping[str, Sequence[tuple[int, float, float]]], path: str | Path,
                    title: str = "Fitness per generation (cf. thesis Fig. 5.19)") -> Path:
    """Save learning curves: for each method, rows (generation, mean fitness, best fitness)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, rows in curves.items():
        arr = np.asarray(rows, dtype=float)
        if arr.size == 0:
            continue
        line, = ax.plot(arr[:, 0], arr[:, 1], label=f"{name}: population mean")
        ax.plot(arr[:, 0], arr[:, 2], "--", color=line.get_color(), label=f"{name}: best")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness f (5.4)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
