"""The tension servo's guarantee (step 3 of the law, see :mod:`.law`): the feasible set, the
reachable box and the admissibility of a step.

θ in rad, l and perimeters in m, times in s from the servo's monotonic clock.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from .. import tension
from ..robot import Robot
from .config import (
    LIMIT_ELONGATION_LOWER,
    LIMIT_ELONGATION_RATE,
    LIMIT_ELONGATION_UPPER,
    LIMIT_THETA_LOWER,
    LIMIT_THETA_UPPER,
    LIMIT_TRACK_MAX,
    LIMIT_TRACK_MIN,
    MODE_TENSIONED,
    ServoConfig,
)


@dataclass
class Reach:
    """Set-points that may have been in force at the motors since the latest measurement.

    Entries are (tick time issued, θ, l), oldest first; a hold is (t, NaN, NaN): a held motor
    stops where it is, which is already inside the box, so a hold adds no point to it.
    """

    items: deque = field(default_factory=deque)

    def push(self, t: float, theta: float, el: float) -> None:
        """Record a set-point (or a hold: NaN) issued at tick time t (s); repeats are merged."""
        if self.items:
            _, th0, l0 = self.items[-1]
            if (th0 == theta and l0 == el) or (math.isnan(theta) and math.isnan(th0)):
                return  # the same command is still in force: the older entry stands for both
        self.items.append((t, theta, el))

    def prune(self, measured_at: float, latency: float) -> None:
        """Forget what cannot have been in force since a measurement taken at ``measured_at``.

        With feedback age + command transport <= ``latency`` (A2), a command issued before
        measured_at − latency reached the motors before the measurement was taken: of those
        only the newest one can still be in force. Everything later is kept, however old
        the measurement is and however many ticks have passed since.
        """
        cutoff = measured_at - latency
        while len(self.items) >= 2 and self.items[1][0] < cutoff:
            self.items.popleft()

    def box(self, theta: float, el: float) -> tuple[float, float, float, float]:
        """Bounding box (θ lo, θ hi, l lo, l hi) of the measured posture and the set-points kept."""
        ths = [theta] + [it[1] for it in self.items if not math.isnan(it[1])]
        els = [el] + [it[2] for it in self.items if not math.isnan(it[2])]
        return min(ths), max(ths), min(els), max(els)


class Guarantee:
    """The feasible set and the admissibility test of :class:`~.law.TensionServo` (its base class).

    It reads the servo's robot, tuning, mode, set-points and measured posture.
    """

    robot: Robot
    config: ServoConfig
    mode: int
    sp_theta: float
    sp_l: float
    meas_theta: float
    meas_l: float

    @property
    def l_lim(self) -> tuple[float, float]:
        return self.robot.elongation.lower, self.robot.elongation.upper

    @property
    def theta_lim(self) -> tuple[float, float]:
        return self.robot.front.lower, self.robot.front.upper

    def perimeter_limits(self) -> tuple[float, float]:
        """[L_min + margin, L_max − margin]: the band the servo keeps the reachable box in, m."""
        m = self.config.perimeter_margin
        return self.robot.track_min_length + m, self.robot.track_max_length - m

    def _projected_measurement(self) -> tuple[float, float]:
        """The measured posture, projected into the feasible set when it is just outside.

        A position loop holds its joint a hair off the set-point (steady-state error, noise):
        at a band edge or a joint limit that alone would make every box infeasible and lock
        the servo in recovery. Within half the perimeter margin (and 1 mrad / 0.1 mm of the
        joint limits) the measurement is projected onto the edge; the margin then covers
        noise + that projection (assumption A3). Farther out, recovery takes over.
        """
        th, el = self.meas_theta, self.meas_l
        tl, tu = self.theta_lim
        if tl - 1e-3 <= th < tl:
            th = tl
        elif tu < th <= tu + 1e-3:
            th = tu
        ll, lu = self.l_lim
        if ll - 1e-4 <= el < ll:
            el = ll
        elif lu < el <= lu + 1e-4:
            el = lu
        lo_p, hi_p = self.perimeter_limits()
        half = 0.5 * self.config.perimeter_margin
        p = tension.perimeter_scalar(self.robot, th, el)
        if lo_p - half <= p < lo_p:
            el = max(el, tension.elongation_for_length_scalar(self.robot, th, lo_p))
        elif hi_p < p <= hi_p + half:
            el = min(el, tension.elongation_for_length_scalar(self.robot, th, hi_p))
        return th, el

    def _box_ok(self, th_lo: float, th_hi: float, l_lo: float, l_hi: float) -> tuple[bool, int]:
        """Is the box inside the feasible set? Returns (ok, LIMIT_* bits of what fails)."""
        bits = 0
        tl, tu = self.theta_lim
        ll, lu = self.l_lim
        if th_lo < tl - 1e-12:
            bits |= LIMIT_THETA_LOWER
        if th_hi > tu + 1e-12:
            bits |= LIMIT_THETA_UPPER
        if l_lo < ll - 1e-12:
            bits |= LIMIT_ELONGATION_LOWER
        if l_hi > lu + 1e-12:
            bits |= LIMIT_ELONGATION_UPPER
        pmin, pmax = tension.perimeter_box_bounds(self.robot, th_lo, th_hi, l_lo, l_hi)
        lo, hi = self.perimeter_limits()
        if pmin < lo - 1e-12:  # 1 pm: floating-point slack of the band edges
            bits |= LIMIT_TRACK_MIN
        if pmax > hi + 1e-12:
            bits |= LIMIT_TRACK_MAX
        return bits == 0, bits

    def _candidate(self, s: float, d_theta: float, l_target_at, box: tuple[float, float, float, float],
                   dt: float) -> tuple[bool, float, float, int, float]:
        """Posture after a fraction s of the θ step: (admissible, θn, ln, limit bits, l wanted)."""
        th_n = self.sp_theta + s * d_theta
        l_want = l_target_at(th_n, s)
        bits = 0
        th_lo, th_hi = min(box[0], th_n), max(box[1], th_n)
        lo_p, hi_p = self.perimeter_limits()
        a_lo, a_hi = tension.box_elongation_band(self.robot, th_lo, th_hi, lo_p, hi_p)
        ln = l_want
        vl = self.config.elongation_rate_max * dt
        if ln > self.sp_l + vl:
            ln, bits = self.sp_l + vl, bits | LIMIT_ELONGATION_RATE
        elif ln < self.sp_l - vl:
            ln, bits = self.sp_l - vl, bits | LIMIT_ELONGATION_RATE
        if ln > a_hi:
            ln, bits = a_hi, bits | (LIMIT_TRACK_MAX if a_hi < self.robot.elongation.upper else LIMIT_ELONGATION_UPPER)
        if ln < a_lo:
            ln, bits = a_lo, bits | (LIMIT_TRACK_MIN if a_lo > self.robot.elongation.lower else LIMIT_ELONGATION_LOWER)
        ok = (a_lo <= box[2] + 1e-15 and box[3] <= a_hi + 1e-15 and a_lo <= ln <= a_hi
              and self.theta_lim[0] <= th_lo and th_hi <= self.theta_lim[1])
        if ok and self.mode == MODE_TENSIONED and abs(ln - l_want) > self.config.sync_tolerance:
            ok = False
        return ok, th_n, ln, bits, l_want

    def _search(self, d_theta: float, l_target_at, box: tuple[float, float, float, float], dt: float):
        """Largest admissible fraction s of the θ step (bisection; admissibility is monotone).

        Returns (s, candidate at s, candidate just past s or None when s = 1).
        """
        cand = self._candidate(1.0, d_theta, l_target_at, box, dt)
        if cand[0]:
            return 1.0, cand, None
        lo_s, hi_s = 0.0, 1.0
        best = self._candidate(0.0, d_theta, l_target_at, box, dt)
        if best[0]:
            for _ in range(self.config.bisection_steps):
                mid = 0.5 * (lo_s + hi_s)
                c = self._candidate(mid, d_theta, l_target_at, box, dt)
                if c[0]:
                    lo_s, best = mid, c
                else:
                    hi_s = mid
        over = self._candidate(hi_s, d_theta, l_target_at, box, dt)
        return lo_s, best, over
