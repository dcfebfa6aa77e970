"""Track-tension monitor of the simulator (thesis §3.1.1.3, equation 3.1).

From the joint state (θ rad, l m) it computes the hull perimeter with
:func:`b2p2_core.tension.hull_perimeter` and classifies it: inside [L_min, L_max] the
track is fine; above L_max it is over-stretched (an event: on the robot the belt or the
lead screw would give); below L_min the belt is slack enough to leave the pulleys'
guides: derailed, and a derailed track stops driving. On the robot somebody has to put
the belt back on: with ``latch_derail`` (default) the tracks stay stopped after the
perimeter is back in range until :meth:`TensionMonitor.rerail` is called.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from ..robot import Robot
from ..tension import hull_perimeter


class TensionEventKind(IntEnum):
    """Values of b2p2_msgs/TensionEvent.kind."""

    OVER_STRETCHED = 1
    DERAILED = 2
    RECOVERED = 3


@dataclass(frozen=True)
class TensionEvent:
    time: float        # s, simulation time
    kind: TensionEventKind
    perimeter: float   # m
    perimeter_min: float
    perimeter_max: float
    theta: float       # rad
    elongation: float  # m


class TensionMonitor:
    """Classifies each joint state and emits events on transitions."""

    def __init__(self, robot: Robot, latch_derail: bool = True, hysteresis: float = 0.0005) -> None:
        self.robot = robot
        self.latch_derail = latch_derail
        self.hysteresis = hysteresis  # m, needed back inside the band before RECOVERED
        self.state = 0  # 0 ok, 1 over, 2 derailed (perimeter below L_min)
        self.derailed = False  # tracks stopped (latched or current)
        self.perimeter = math.nan
        self.events: list[TensionEvent] = []
        self.counts = {k: 0 for k in TensionEventKind}

    def update(self, t: float, theta: float, elongation: float) -> list[TensionEvent]:
        """Feed one joint state; returns the events it triggers (also appended to ``events``)."""
        r = self.robot
        p = float(hull_perimeter(r, theta, elongation))
        self.perimeter = p
        lo, hi, h = r.track_min_length, r.track_max_length, self.hysteresis
        new = self.state
        if p > hi:
            new = 1
        elif p < lo:
            new = 2
        elif lo + h <= p <= hi - h:
            new = 0
        out: list[TensionEvent] = []
        if new != self.state:
            kind = {1: TensionEventKind.OVER_STRETCHED, 2: TensionEventKind.DERAILED, 0: TensionEventKind.RECOVERED}[new]
            out.append(TensionEvent(t, kind, p, lo, hi, theta, elongation))
            self.counts[kind] += 1
            self.state = new
        if new == 2:
            self.derailed = True
        elif new == 0 and not self.latch_derail:
            self.derailed = False
        self.events.extend(out)
        return out

    def rerail(self) -> bool:
        """Put the belts back (only possible with the perimeter in range); True on success."""
        if self.state == 2:
            return False
        self.derailed = False
        return True
