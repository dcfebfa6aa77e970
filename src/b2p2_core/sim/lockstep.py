"""Simulated time paced by the control stack: the simulator never runs ahead of it (no ROS).

The simulated robot must do on a starved machine exactly what it does on an idle one, only
slower in wall time. The simulator therefore steps physics only while every *participant*
of the control loop (drivers, servo, climber) has caught up with simulated time: each
participant reports its progress (the simulated time up to which it has done its work:
the stamp of its last output, the time its last serial command reached the simulated
board, ...), and the step from ``t`` to ``t + dt`` is allowed only when, for every active
participant, ``t + dt - progress <= max_lag``. ``max_lag`` (s of simulated time) is the
participant's own period plus the slack of its timer grid, so on an idle machine the gate
costs nothing and on a loaded one it holds time until the late participant has run.

A participant is active from its first report (the simulator runs free until the stack is
up). One that makes no progress for ``timeout`` wall seconds while it holds the simulation
is declared *lost* (a killed or hung process): the gate stops waiting for it, so the
watchdogs of the others (in simulated time) see it gone and act as they would on the
robot. It is active again from its next report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Participant:
    """One member of the control loop as the gate sees it."""

    name: str
    max_lag: float                 # s of simulated time it may lag behind
    progress: float = -math.inf    # simulated time it has caught up to, s
    last_report: float = -math.inf  # wall time of its last progress, s
    active: bool = False
    lost: bool = False
    holds: int = 0                 # times it held the simulation
    held_for: float = 0.0          # wall s it held the simulation, in total
    losses: int = 0


class LockstepGate:
    """Decides whether simulated time may advance (see the module docstring)."""

    def __init__(self, timeout: float = 5.0) -> None:
        """``timeout``: wall s without progress after which a holding participant is lost."""
        if not timeout > 0:
            raise ValueError("timeout must be > 0")
        self.timeout = float(timeout)
        self.participants: dict[str, Participant] = {}
        self._holding: Participant | None = None
        self._hold_since = 0.0

    def add(self, name: str, max_lag: float) -> Participant:
        """Declare a participant; it gates nothing until its first report."""
        if not max_lag >= 0:
            raise ValueError(f"{name}: max_lag must be >= 0")
        p = self.participants.get(name)
        if p is None:
            p = self.participants[name] = Participant(name, float(max_lag))
        else:
            p.max_lag = float(max_lag)
        return p

    def report(self, name: str, sim_time: float, wall: float) -> bool:
        """Progress of ``name`` up to ``sim_time`` (s), seen at ``wall`` (s). True when this
        report brings a lost participant back."""
        p = self.participants[name]
        if p.active and sim_time <= p.progress:
            return False  # no progress: the same report again
        back = p.lost
        p.progress = max(p.progress, float(sim_time))
        p.last_report = wall
        p.active, p.lost = True, False
        return back

    def holder(self, next_time: float, wall: float) -> tuple[Participant | None, list[Participant]]:
        """The participant that forbids stepping to ``next_time`` (None: step), and those
        declared lost by this call (to be logged)."""
        lost: list[Participant] = []
        for p in self.participants.values():
            if not p.active or p.lost or next_time - p.progress <= p.max_lag + 1e-9:
                continue
            if wall - p.last_report > self.timeout:
                p.lost = True
                p.losses += 1
                lost.append(p)
                continue
            self._start_hold(p, wall)
            return p, lost
        self._start_hold(None, wall)
        return None, lost

    def _start_hold(self, p: Participant | None, wall: float) -> None:
        cur = self._holding
        if cur is p:
            return
        if cur is not None:
            cur.held_for += wall - self._hold_since
        if p is not None:
            p.holds += 1
        self._holding, self._hold_since = p, wall

    def held_total(self, wall: float) -> float:
        """Wall s the gate has held the simulation so far, all participants."""
        extra = wall - self._hold_since if self._holding is not None else 0.0
        return sum(p.held_for for p in self.participants.values()) + extra
