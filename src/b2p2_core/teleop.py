"""Joystick teleoperation logic (no ROS): Joy axes/buttons -> B2P2 commands.

Propulsion follows teleop_twist_joy (same parameter names: ``require_enable_button``,
``enable_button``, ``enable_turbo_button``, ``axis_linear.x``, ``scale_linear.x``,
``scale_linear_turbo.x``, ``axis_angular.yaw``, ``scale_angular.yaw``,
``scale_angular_turbo.yaw``, ``inverted_reverse``): a Twist (linear.x m/s, angular.z
rad/s, base_link) while the enable (deadman) or the turbo button is held.

B2P2 extras: the front part (theta rate or position from one axis), the elongation l
(relaxed mode only, as a rate), the tensioned/relaxed switch, engage / disengage of the
stair climber, emergency stop set / release.

Safety (the rule): while commanding, every Joy message gives a fresh command; when the
enable button is released, the joystick is lost, or no Joy arrives for ``joy_timeout``
s, exactly ONE zero command (zero Twist + zero-rate front command) is emitted, then
nothing until the operator enables again. The last command is never repeated.
After a joystick loss or a Joy timeout, motion needs a *fresh* enable: a Joy with the
enable (and turbo) button released must arrive first (so a Joy message still in flight
when the loss was reported, with the button held, cannot restart the robot).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

MODE_KEEP, MODE_TENSIONED, MODE_RELAXED = 0, 1, 2
COMMAND_POSITION, COMMAND_RATE = 0, 1


@dataclass
class TeleopConfig:
    # teleop_twist_joy names (dots become underscores here; the node maps them)
    require_enable_button: bool = True
    enable_button: int = 0
    enable_turbo_button: int = -1
    axis_linear_x: int = 1
    scale_linear_x: float = 0.5            # m/s at full deflection
    scale_linear_turbo_x: float = 1.0
    axis_angular_yaw: int = 0
    scale_angular_yaw: float = 1.0         # rad/s at full deflection
    scale_angular_turbo_yaw: float = 2.0
    inverted_reverse: bool = False
    # B2P2
    front_command: str = "rate"            # "rate" (rad/s) or "position" (rad)
    axis_front: int = 4
    scale_front: float = 0.5               # rad/s (rate) or rad (position) at full deflection
    front_offset: float = 0.0              # rad, position mode: theta at rest
    axis_elongation: int = 3
    scale_elongation: float = 0.03         # m/s at full deflection (relaxed mode only)
    elongation_lower: float = 0.0          # m (position mode integration limits)
    elongation_upper: float = 0.20
    axis_deadband: float = 0.0             # extra |axis| below which the B2P2 axes read 0
    mode_toggle_button: int = 3            # tensioned <-> relaxed
    engage_button: int = 2                 # stair climber on (to climb)
    descend_button: int = -1               # stair climber on to descend (facing down the stair); -1: none
    disengage_button: int = 1              # stair climber off
    estop_button: int = 6                  # emergency stop ON
    estop_release_button: int = 7          # emergency stop OFF (needs the enable button held)
    joy_timeout: float = 0.5               # s of Joy silence -> stop
    max_linear: float = 1.5                # m/s clamp (thesis max speed)
    max_angular: float = 9.7               # rad/s clamp (2 x 1.5 / 0.31 track gauge)
    climber_requires_enable: bool = True   # releasing enable while climbing disengages
    estop_on_joy_loss: bool = False
    # named postures (b2p2_control/config/postures.yaml) on buttons: postures[i] on posture_buttons[i]
    postures: tuple[str, ...] = ("flat", "stair_approach", "stowed")
    posture_buttons: tuple[int, ...] = (-1, -1, -1)  # -1: that posture has no button

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> TeleopConfig:
        names = {f.name: f for f in fields(TeleopConfig)}
        kw: dict[str, Any] = {}
        for k, v in d.items():
            key = k.replace(".", "_")
            if key not in names:
                raise ValueError(f"teleop: unknown parameter {k!r}")
            kw[key] = tuple(v) if isinstance(v, list) else v
        cfg = TeleopConfig(**kw)
        cfg.validate()
        return cfg

    def validate(self) -> None:
        if len(self.postures) != len(self.posture_buttons):
            raise ValueError("postures and posture_buttons need the same length")
        if self.front_command not in ("rate", "position"):
            raise ValueError("front_command must be 'rate' or 'position'")
        if not self.joy_timeout > 0:
            raise ValueError("joy_timeout must be > 0")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"{f.name} must be finite")


@dataclass(frozen=True)
class TwistCmd:
    linear_x: float
    angular_z: float


@dataclass(frozen=True)
class FrontCmd:
    mode: int
    command_type: int
    theta: float
    elongation: float
    theta_rate: float
    elongation_rate: float


@dataclass
class TeleopOutput:
    twist: TwistCmd | None = None
    front: FrontCmd | None = None
    estop: bool | None = None          # publish emergency_stop with this value
    engage: bool | None = None         # call stair_climber/engage with this value
    descend: bool = False              # ... engaging to descend (EngageClimber DIRECTION_DOWN)
    stop_reason: str = ""              # set when this output is the one zero command
    posture: str = ""                  # start moving to this named posture (through the planner)
    posture_cancel: str = ""           # stop the posture under way, for this reason
    events: list[str] = field(default_factory=list)


ZERO_TWIST = TwistCmd(0.0, 0.0)
ZERO_FRONT = FrontCmd(MODE_KEEP, COMMAND_RATE, math.nan, math.nan, 0.0, 0.0)


class TeleopLogic:
    def __init__(self, cfg: TeleopConfig) -> None:
        cfg.validate()
        self.cfg = cfg
        self.active = False                 # the last emitted command was a motion command
        self.last_joy = -math.inf           # time of the last Joy
        self.joy_connected = True
        self.prev_buttons: list[int] = []
        self.mode = MODE_KEEP               # desired tensioned/relaxed mode (KEEP until toggled)
        self.measured_mode = MODE_TENSIONED
        self.measured_elongation = math.nan
        self.elongation_target = math.nan
        self.climber_engaged = False
        self.armed = True                   # False after a loss/timeout until enable is seen released
        self.posture = ""                   # the named posture under way ("" = none): the front part is its
        self.stops = 0
        self.malformed = 0
        self.last_time = math.nan

    # -- inputs from the node ----------------------------------------------------
    def set_measured(self, mode: int, elongation: float) -> None:
        if mode in (MODE_TENSIONED, MODE_RELAXED):
            self.measured_mode = mode
        if math.isfinite(elongation):
            self.measured_elongation = elongation

    def set_climber_engaged(self, engaged: bool) -> None:
        self.climber_engaged = engaged

    def posture_ended(self) -> None:
        """The posture under way was reached or given up (the node's posture mover says)."""
        self.posture = ""

    # -- helpers -------------------------------------------------------------------
    def _button(self, buttons: Sequence[int], i: int) -> bool:
        return 0 <= i < len(buttons) and bool(buttons[i])

    def _axis(self, axes: Sequence[float], i: int) -> float:
        if not 0 <= i < len(axes):
            return 0.0
        v = float(axes[i])
        if not math.isfinite(v):
            self.malformed += 1
            return 0.0
        return max(-1.0, min(1.0, v))

    def _pressed(self, buttons: Sequence[int], i: int) -> bool:
        """Rising edge of button i since the previous Joy."""
        return self._button(buttons, i) and not self._button(self.prev_buttons, i)

    def _stop(self, out: TeleopOutput, reason: str) -> TeleopOutput:
        if self.posture:
            out.posture_cancel, self.posture = reason, ""
        if self.active:
            out.twist = ZERO_TWIST
            out.front = ZERO_FRONT
            out.stop_reason = reason
            self.active = False
            self.stops += 1
        return out

    @property
    def effective_mode(self) -> int:
        return self.mode if self.mode != MODE_KEEP else self.measured_mode

    # -- events --------------------------------------------------------------------
    def on_joy_lost(self, now: float, reason: str = "joystick lost") -> TeleopOutput:
        out = TeleopOutput()
        self.joy_connected = False
        self.prev_buttons = []
        self.armed = False
        if self.climber_engaged:
            out.engage = False
            out.events.append("disengage: " + reason)
        if self.cfg.estop_on_joy_loss:
            out.estop = True
        return self._stop(out, reason)

    def on_tick(self, now: float) -> TeleopOutput:
        """Periodic check (the node's timer): Joy silence beyond joy_timeout stops."""
        out = TeleopOutput()
        if self.active and now - self.last_joy > self.cfg.joy_timeout:
            self.armed = False
            if self.climber_engaged:
                out.engage = False
            return self._stop(out, f"no Joy for {now - self.last_joy:.3f} s")
        return out

    def on_joy(self, axes: Sequence[float], buttons: Sequence[int], now: float) -> TeleopOutput:
        c = self.cfg
        out = TeleopOutput()
        dt = now - self.last_joy if math.isfinite(self.last_joy) else 0.0
        dt = min(max(dt, 0.0), c.joy_timeout)
        self.last_joy = now
        self.joy_connected = True
        try:
            buttons = [int(b) for b in buttons]
        except (TypeError, ValueError):
            self.malformed += 1
            buttons = []

        # one-shot buttons (edges)
        if self._pressed(buttons, c.estop_button):
            out.estop = True
            out.events.append("emergency stop")
        enable = self._button(buttons, c.enable_button) or not c.require_enable_button
        turbo = self._button(buttons, c.enable_turbo_button)
        if self._pressed(buttons, c.estop_release_button) and out.estop is None:
            if enable or turbo:
                out.estop = False
                out.events.append("emergency stop released")
            else:
                out.events.append("emergency stop release ignored: hold the enable button")
        if self._pressed(buttons, c.engage_button):
            out.engage = True
        if self._pressed(buttons, c.descend_button):
            out.engage, out.descend = True, True
        if self._pressed(buttons, c.disengage_button):
            out.engage = False
        if self._pressed(buttons, c.mode_toggle_button):
            self.mode = MODE_RELAXED if self.effective_mode == MODE_TENSIONED else MODE_TENSIONED
            self.elongation_target = math.nan
            out.events.append("mode " + ("relaxed" if self.mode == MODE_RELAXED else "tensioned"))
        wanted = next((name for name, b in zip(c.postures, c.posture_buttons) if b >= 0 and self._pressed(buttons, b)),
                      "")
        self.prev_buttons = buttons

        if not (enable or turbo):
            self.armed = True
        elif not self.armed:
            out.events.append("release and press the enable button again to move")
            return out
        if not (enable or turbo):
            if self.climber_engaged and c.climber_requires_enable and out.engage is None:
                out.engage = False
            return self._stop(out, "enable released")
        if self.climber_engaged and out.engage is not True:
            # the climber drives; the operator's deadman only keeps it allowed
            return self._stop(out, "stair climber engaged")
        if out.estop:
            return self._stop(out, "emergency stop")

        lin_scale = c.scale_linear_turbo_x if turbo else c.scale_linear_x
        ang_scale = c.scale_angular_turbo_yaw if turbo else c.scale_angular_yaw
        lin = self._axis(axes, c.axis_linear_x) * lin_scale
        ang = self._axis(axes, c.axis_angular_yaw) * ang_scale
        if c.inverted_reverse and lin < 0:
            ang = -ang
        lin = max(-c.max_linear, min(c.max_linear, lin))
        ang = max(-c.max_angular, min(c.max_angular, ang))
        out.twist = TwistCmd(lin + 0.0, ang + 0.0)

        fa = self._axis(axes, c.axis_front)
        ea = self._axis(axes, c.axis_elongation)
        if abs(fa) < c.axis_deadband:
            fa = 0.0
        if abs(ea) < c.axis_deadband:
            ea = 0.0
        self.active = True
        if wanted:  # a posture (relaxed mode, through the planner): the posture mover drives the front part
            out.posture, self.posture, self.mode, self.elongation_target = wanted, wanted, MODE_RELAXED, math.nan
            out.events.append(f"posture {wanted}")
            return out
        if self.posture:
            if not (fa or ea):
                return out
            out.posture_cancel, self.posture = "the front-part axes moved", ""
        relaxed = self.effective_mode == MODE_RELAXED
        erate = ea * c.scale_elongation if relaxed else 0.0
        if c.front_command == "rate":
            out.front = FrontCmd(self.mode, COMMAND_RATE, math.nan, math.nan, fa * c.scale_front + 0.0, erate + 0.0)
        else:
            el = math.nan
            if relaxed:
                if not math.isfinite(self.elongation_target) and math.isfinite(self.measured_elongation):
                    self.elongation_target = self.measured_elongation
                if math.isfinite(self.elongation_target) and erate:
                    self.elongation_target = min(c.elongation_upper,
                                                 max(c.elongation_lower, self.elongation_target + erate * dt))
                el = self.elongation_target
            out.front = FrontCmd(self.mode, COMMAND_POSITION, c.front_offset + fa * c.scale_front, el, 0.0, 0.0)
        return out
