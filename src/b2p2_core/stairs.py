"""The one stair format of the project (YAML), shared by every simulator and tool.

A stair is a profile in the vertical plane of the robot's travel (x forward, z up, m):
flat ground of length ``approach`` in front of the first riser, then steps, each a
``rise`` (vertical riser height, m) and a ``run`` (horizontal tread depth, m), with an
optional ``landing`` (extra flat length after that step's tread, m); after the last
step a top landing of length ``top``. The first riser stands at x = ``approach``.

YAML (file or inline string)::

    name: thesis_real            # optional
    approach: 1.0                # m of flat ground before the first riser (default 1.0)
    top: 1.5                     # m of landing after the last step (default 1.5)
    width: 1.2                   # m, lateral extent for 3-D simulators (default 1.2)
    start: bottom                # where the robot starts: bottom (before the first riser, facing
                                 # up the stair; default) or top (on the top landing, facing down)
    steps:                       # explicit list ...
      - {rise: 0.20, run: 0.25}
      - {rise: 0.20, run: 0.25, landing: 0.5}
    repeat:                      # ... and/or groups: count x (rise, run), appended in order
      - {count: 10, rise: 0.20, run: 0.25}

Command-line shorthand (:func:`parse_stair_spec`): ``10x0.20x0.25`` (count x rise x
run), several groups joined by ``+`` (``3x0.10x0.30+3x0.20x0.30``), a named stair from
:data:`NAMED_STAIRS`, or a path to a YAML file.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml


@dataclass(frozen=True)
class Step:
    """One step: riser height and tread depth (m), extra landing after the tread (m)."""

    rise: float
    run: float
    landing: float = 0.0

    def __post_init__(self) -> None:
        for name in ("rise", "run", "landing"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"step {name} must be finite, got {v!r}")
        if self.rise < 0.0 or self.run <= 0.0 or self.landing < 0.0:
            raise ValueError(f"step needs rise >= 0, run > 0, landing >= 0: {self}")


#: where a robot may start on a stair (``Stair.start``)
STARTS = ("bottom", "top")


@dataclass(frozen=True)
class Stair:
    """A staircase profile (see the module docstring for the YAML)."""

    steps: tuple[Step, ...]
    approach: float = 1.0
    top: float = 1.5
    width: float = 1.2
    name: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict, compare=False)
    #: where the robot starts: "bottom" (facing up the stair) or "top" (on the top landing, facing down)
    start: str = "bottom"

    def __post_init__(self) -> None:
        if self.approach < 0 or self.top < 0 or self.width <= 0:
            raise ValueError("stair needs approach >= 0, top >= 0, width > 0")
        if self.start not in STARTS:
            raise ValueError(f"stair start must be one of {', '.join(STARTS)}, got {self.start!r}")

    @property
    def height(self) -> float:
        """Total rise, m."""
        return float(sum(s.rise for s in self.steps))

    @property
    def length(self) -> float:
        """Horizontal length from x = 0 to the end of the top landing, m."""
        return self.approach + float(sum(s.run + s.landing for s in self.steps)) + self.top

    def nosings(self) -> np.ndarray:
        """(n, 2) array of the step nosings (x, z): the top front edge of each riser."""
        out, x, z = [], self.approach, 0.0
        for s in self.steps:
            z += s.rise
            out.append((x, z))
            x += s.run + s.landing
        return np.array(out, dtype=float).reshape(-1, 2)

    def polyline(self) -> np.ndarray:
        """(m, 2) vertices (x, z) of the profile from x = 0 to the end, risers vertical."""
        pts = [(0.0, 0.0)]
        x, z = self.approach, 0.0
        for s in self.steps:
            pts.append((x, z))
            z += s.rise
            pts.append((x, z))
            x += s.run + s.landing
        pts.append((x + self.top, z))
        return np.array(pts, dtype=float)

    def height_at(self, x: np.ndarray | float) -> np.ndarray:
        """Ground height z(x) (m); at a riser's x the upper value. Vectorised."""
        xs = np.asarray(x, dtype=float)
        edges = self.nosings()
        if len(edges) == 0:
            return np.zeros_like(xs)
        idx = np.searchsorted(edges[:, 0], xs, side="right")
        heights = np.concatenate([[0.0], edges[:, 1]])
        return heights[idx]

    def to_mapping(self) -> dict[str, Any]:
        """Plain data for YAML (explicit step list)."""
        steps = []
        for s in self.steps:
            d: dict[str, float] = {"rise": s.rise, "run": s.run}
            if s.landing:
                d["landing"] = s.landing
            steps.append(d)
        out: dict[str, Any] = {"approach": self.approach, "top": self.top, "width": self.width, "steps": steps}
        if self.start != "bottom":
            out["start"] = self.start
        if self.name:
            out = {"name": self.name, **out}
        return out

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_mapping(), sort_keys=False)


def regular(count: int, rise: float, run: float, **kw: Any) -> Stair:
    """``count`` identical steps."""
    return Stair(steps=tuple(Step(rise, run) for _ in range(count)), **kw)


def stair_from_mapping(data: Mapping[str, Any]) -> Stair:
    """Build a :class:`Stair` from parsed YAML (see the module docstring)."""
    if not isinstance(data, Mapping):
        raise ValueError("a stair must be a mapping with 'steps' and/or 'repeat'")
    steps: list[Step] = []
    for item in data.get("steps", []) or []:
        steps.append(Step(float(item["rise"]), float(item["run"]), float(item.get("landing", 0.0))))
    for group in data.get("repeat", []) or []:
        count = int(group["count"])
        if count < 0:
            raise ValueError("repeat count must be >= 0")
        steps.extend(Step(float(group["rise"]), float(group["run"]), float(group.get("landing", 0.0)))
                     for _ in range(count))
    known = {"name", "approach", "top", "width", "steps", "repeat", "start"}
    return Stair(
        steps=tuple(steps),
        approach=float(data.get("approach", 1.0)),
        top=float(data.get("top", 1.5)),
        width=float(data.get("width", 1.2)),
        name=str(data.get("name", "")),
        extra={k: v for k, v in data.items() if k not in known},
        start=str(data.get("start", "bottom")),
    )


def load_stair(path: str | Path) -> Stair:
    """Read a stair YAML file."""
    with open(path, encoding="utf-8") as fh:
        return stair_from_mapping(yaml.safe_load(fh))


#: Stairs named in the thesis (SPEC.md §5).
NAMED_STAIRS: dict[str, Stair] = {
    # The real stair B2P2 climbed autonomously: 10 steps 0.20 m rise x 0.25 m run.
    "thesis_real": regular(10, 0.20, 0.25, name="thesis_real"),
    # The GA training stair: 3 x (0.10 x 0.30), 3 x (0.20 x 0.30), 3 x (0.15 x 0.25).
    "thesis_training": Stair(
        steps=tuple([Step(0.10, 0.30)] * 3 + [Step(0.20, 0.30)] * 3 + [Step(0.15, 0.25)] * 3),
        name="thesis_training",
    ),
    # The stair of the ZMP experiment (§3.3.3): 0.15 m rise x 0.28 m run.
    "thesis_zmp": regular(10, 0.15, 0.28, name="thesis_zmp"),
    # A single 0.20 m curb (§3.1.2.1 "trottoir").
    "curb_020": Stair(steps=(Step(0.20, 2.0),), top=0.5, name="curb_020"),
    # A single 0.25 m step: the highest rise of Fig. 5.21's grid (the climber's second training stair).
    "curb_025": Stair(steps=(Step(0.25, 0.50),), name="curb_025"),
    "flat": Stair(steps=(), top=5.0, name="flat"),
}

_GROUP = re.compile(r"^\s*(\d+)\s*[xX*]\s*([0-9.]+)\s*[xX*]\s*([0-9.]+)\s*$")


def parse_stair_spec(spec: str) -> Stair:
    """A stair from a CLI argument: a name, a YAML path, or ``NxRISExRUN[+...]``."""
    if spec in NAMED_STAIRS:
        return NAMED_STAIRS[spec]
    p = Path(spec)
    if p.suffix in (".yaml", ".yml") or p.is_file():
        return load_stair(p)
    steps: list[Step] = []
    for part in spec.split("+"):
        m = _GROUP.match(part)
        if not m:
            raise ValueError(
                f"cannot read stair {spec!r}: give a name ({', '.join(sorted(NAMED_STAIRS))}), "
                "a YAML file, or COUNTxRISExRUN groups joined by '+', e.g. 10x0.20x0.25"
            )
        steps.extend(Step(float(m.group(2)), float(m.group(3))) for _ in range(int(m.group(1))))
    return Stair(steps=tuple(steps), name=spec)


