"""Climb analysis of a bag (thesis §3.1.2.2 Table 3.1 / Fig. 3.12, §3.3.3 Fig. 3.19), ROS-free.

One pass over the bag collects the chassis inclination β (nose up > 0, from imu/chassis,
else sim/ground_truth), the joint states (θ, l, track speeds), the climber, tension-servo,
simulator and sensor-board messages and every topic's reception times. From them:

* mass transfers (MT): the chassis tipping forward over a nosing, i.e. a nose-down
  rotation of the chassis. Found on β smoothed by a Savitzky–Golay filter: an episode
  where β̇ < −``mt_rate_threshold`` (core), extended while β̇ < −``mt_rate_release``,
  merged across gaps < ``mt_merge_gap``, kept if β drops by ≥ ``mt_min_drop`` over
  ≥ ``mt_min_duration``. Per MT: max β, max |β̇|, mean |β̇|, max |β̈|, mean β̈ and mean |β̈|
  (Table 3.1 reports the mean angular acceleration, the mean and the max angular velocity
  of the chassis during the MT).
* phases A1 (approach), A2 (intermediate steps), A3 (last step): from the climber's state
  when recorded, else from β and the MTs (A1 until β leaves its initial level, A3 from the
  end of the next-to-last MT to the end of the last one, A2 between).
* steps climbed: the simulator's count, else the climber's, else the number of MTs.
* CoG and ZMP (horizontal distance ahead of axle 1, m) from θ, l, β and the base motion
  (simulator pose, else track odometry), with b2p2_core.stability (3.24–3.30).
* tension-limit violations (hull perimeter of the measured posture outside
  [L_min, L_max], the servo's violation counter and limit bits, simulator events),
  controller engagement, sensor health (rates, gaps, sensor-board rejected frames,
  recorder lost-message counts).
Angles in the report are in degrees, times in s from the bag start.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import kinematics as kin
from ..robot import load_robot
from ..stability import GRAVITY
from ..tension import hull_perimeter
from . import cdr
from .reader import BagReader, Decoder

DEG = 180.0 / math.pi


@dataclass
class AnalysisConfig:
    resample_hz: float = 100.0  # grid of the β analysis, Hz
    smooth_window: float = 0.25  # Savitzky–Golay window, s
    mt_rate_threshold: float = 4.0  # deg/s
    mt_rate_release: float = 1.0  # deg/s
    mt_min_drop: float = 4.0  # deg
    mt_min_duration: float = 0.1  # s
    mt_min_start: float = 5.0  # deg: a mass transfer starts nose up (a dip from level is not one)
    mt_merge_gap: float = 0.15  # s
    rise_threshold: float = 3.0  # deg above the initial inclination that ends the approach
    gap_factor: float = 4.0  # a gap is longer than gap_factor × median period ...
    min_gap: float = 0.05  # ... and than this, s
    cog_hz: float = 50.0  # grid of the CoG / ZMP trajectories, Hz
    max_decode_hz: float = 250.0  # IMU / joint states decoded at most this often per topic (grids ≤ 100 Hz)
    joint_states_topic: str = ""  # the robot's joint states ("": <namespace of imu/chassis>/joint_states)
    zmp: bool = True


@dataclass
class Series:
    """What the pass over the bag collected (times in ns of the bag's log clock)."""

    start_ns: int = 0
    topic_times: dict[str, list[int]] = field(default_factory=dict)
    topic_types: dict[str, str] = field(default_factory=dict)
    beta_t: list[float] = field(default_factory=list)
    beta: list[float] = field(default_factory=list)
    beta_source: str = ""
    gt_t: list[float] = field(default_factory=list)
    # x, z, inclination, cog_x, zmp_x, steps climbed, tipped, y, yaw, steps descended, stability margin
    gt: list[tuple[float, ...]] = field(default_factory=list)
    js_t: list[float] = field(default_factory=list)
    js: list[tuple[float, float, float, float]] = field(default_factory=list)  # theta, l, v_left, v_right (rad/s)
    climber: list[tuple[float, int, bool, int, str, bool]] = field(default_factory=list)  # ..., descending
    tension: list[tuple[float, int, int, float, int]] = field(default_factory=list)  # mode, limits, perimeter, violations
    tension_events: list[tuple[float, int, float]] = field(default_factory=list)
    sensor_board: list[tuple[float, dict[str, float]]] = field(default_factory=list)
    commands: dict[str, int] = field(default_factory=dict)
    decode_errors: dict[str, int] = field(default_factory=dict)


def _suffix(topic: str, name: str) -> bool:
    return topic == "/" + name or topic.endswith("/" + name)


def robot_joint_states_topic(topics: dict[str, Any], imu_topic: str | None) -> str | None:
    """The robot's sensor_msgs/JointState topic (θ, l, track joints) among ``topics`` (name → info).

    Only a topic named exactly ``<ns>/joint_states`` counts, not e.g. ``/sensor_board/joint_states``
    (the IR support servo, recorded too by a bringup with --all): the one in the namespace of
    the chassis IMU if there is one, else the one with the shortest name.
    """
    cands = sorted((n for n, i in topics.items() if n.rsplit("/", 1)[-1] == "joint_states"
                    and getattr(i, "type", "sensor_msgs/msg/JointState") == "sensor_msgs/msg/JointState"),
                   key=lambda n: (n.count("/"), n))
    if imu_topic is not None and imu_topic.endswith("/imu/chassis"):
        ns = imu_topic[:-len("/imu/chassis")]
        if ns + "/joint_states" in cands:
            return ns + "/joint_states"
    plain = [n for n in cands if "/sensor_board/" not in n]
    return (plain or cands or [None])[0]


def _stamp_aligned(stamps: np.ndarray, logs: np.ndarray) -> np.ndarray:
    """Sensor stamps moved onto the log clock (median offset); log times if stamps unusable."""
    if len(stamps) < 2 or np.any(stamps <= 0) or np.any(np.diff(stamps) < 0):
        return logs
    return stamps - np.median(stamps - logs)


def collect(reader: BagReader, cfg: AnalysisConfig | None = None) -> Series:
    cfg = cfg or AnalysisConfig()
    min_dt = int(1e9 / cfg.max_decode_hz) if cfg.max_decode_hz > 0 else 0
    s = Series(start_ns=reader.start_ns)
    dec = Decoder(reader)
    t0 = reader.start_ns
    imu_topic = next((t for t in reader.topics if _suffix(t, "imu/chassis")), None)
    js_topic = cfg.joint_states_topic or robot_joint_states_topic(reader.topics, imu_topic)
    js_names: dict[tuple[str, ...], tuple[int, int, int, int]] = {}
    imu_stamps: list[int] = []
    imu_logs: list[int] = []
    js_stamps: list[int] = []
    js_logs: list[int] = []
    handlers: dict[str, Callable[[Any], None]] = {}

    def generic(topic: str, fn: Callable[[float, Any], None]) -> Callable[[Any], None]:
        def h(m: Any) -> None:
            try:
                fn((m.log_time - t0) / 1e9, dec.decode(m))
            except Exception:  # noqa: BLE001 - a malformed message is counted, not fatal
                s.decode_errors[topic] = s.decode_errors.get(topic, 0) + 1
        return h

    last_decoded: dict[str, int] = {}  # decode throttle, per topic
    never = -(1 << 62)

    def on_imu(m: Any) -> None:
        if m.log_time - last_decoded.get(m.topic, never) < min_dt:
            return
        last_decoded[m.topic] = m.log_time
        try:
            st, x, y, z, w = cdr.imu_stamp_orientation(m.data)
        except (cdr.CdrError, ValueError, IndexError, Exception):  # noqa: BLE001
            s.decode_errors[m.topic] = s.decode_errors.get(m.topic, 0) + 1
            return
        sinp = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
        s.beta.append(-math.asin(sinp))  # REP 103 pitch is nose-down positive
        imu_stamps.append(st)
        imu_logs.append(m.log_time)

    js_cache: dict[str, Any] = {}

    def on_js(m: Any) -> None:
        if m.log_time - last_decoded.get(m.topic, never) < min_dt:
            return
        last_decoded[m.topic] = m.log_time
        try:
            st, names, pos, vel = cdr.joint_state(m.data, js_cache)
        except Exception:  # noqa: BLE001
            s.decode_errors[m.topic] = s.decode_errors.get(m.topic, 0) + 1
            return
        key = tuple(names)
        idx = js_names.get(key)
        if idx is None:
            idx = tuple(names.index(n) if n in names else -1 for n in
                        ("front_joint", "elongation_joint", "left_track_joint", "right_track_joint"))  # type: ignore[assignment]
            js_names[key] = idx  # type: ignore[assignment]
        if max(idx) < 0:
            return  # none of the robot's joints (another JointState publisher on the topic): no NaN row
        th = pos[idx[0]] if 0 <= idx[0] < len(pos) else math.nan
        el = pos[idx[1]] if 0 <= idx[1] < len(pos) else math.nan
        vl = vel[idx[2]] if 0 <= idx[2] < len(vel) else math.nan
        vr = vel[idx[3]] if 0 <= idx[3] < len(vel) else math.nan
        s.js.append((th, el, vl, vr))
        js_stamps.append(st)
        js_logs.append(m.log_time)

    def on_gt(t: float, g: Any) -> None:
        q = g.pose.orientation
        sinp = max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x)))
        s.gt_t.append(t)
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        s.gt.append((g.pose.position.x, g.pose.position.z, -math.asin(sinp), g.centre_of_gravity.x, g.zmp.x,
                     float(g.steps_climbed), float(g.tipped_over), g.pose.position.y, yaw,
                     float(getattr(g, "steps_descended", 0)), float(g.stability_margin)))

    def on_climber(t: float, c: Any) -> None:
        s.climber.append((t, int(c.state), bool(c.engaged), int(c.steps_climbed), str(c.reason),
                          bool(getattr(c, "descending", False))))

    def on_tension(t: float, c: Any) -> None:
        s.tension.append((t, int(c.mode), int(c.active_limits), float(c.perimeter), int(c.violations)))

    def on_tevent(t: float, e: Any) -> None:
        s.tension_events.append((t, int(e.kind), float(e.perimeter)))

    def on_board(t: float, b: Any) -> None:
        s.sensor_board.append((t, {k: float(getattr(b, k)) for k in (
            "frames_ok", "frames_rejected", "checksum_errors", "length_errors", "version_errors", "sequence_gaps",
            "bytes_discarded", "reconnects", "frame_rate")} | {"connected": float(bool(b.connected))}))

    def on_command(t: float, c: Any) -> None:
        src = str(c.source) or "?"
        s.commands[src] = s.commands.get(src, 0) + 1

    by_suffix = {"sim/ground_truth": on_gt, "stair_climber/state": on_climber, "front_part/state": on_tension,
                 "sim/tension_events": on_tevent, "sensor_board/status": on_board, "front_part/command": on_command}
    for name, info in reader.topics.items():
        s.topic_times[name] = []
        s.topic_types[name] = info.type
        if name == imu_topic and info.type == "sensor_msgs/msg/Imu":
            handlers[name] = on_imu
        elif name == js_topic and info.type == "sensor_msgs/msg/JointState":
            handlers[name] = on_js
        else:
            on = next((f for suffix, f in by_suffix.items() if _suffix(name, suffix)), None)
            if on is not None:
                handlers[name] = generic(name, on)
    times = s.topic_times
    for m in reader.messages():
        times[m.topic].append(m.log_time)
        h = handlers.get(m.topic)
        if h is not None:
            h(m)
    if s.beta:
        s.beta_t = list((_stamp_aligned(np.array(imu_stamps, dtype=np.int64), np.array(imu_logs, dtype=np.int64))
                         - t0) / 1e9)
        s.beta_source = imu_topic or ""
    elif s.gt:
        s.beta_t = list(s.gt_t)
        s.beta = [g[2] for g in s.gt]
        s.beta_source = "sim/ground_truth"
    if s.js:
        s.js_t = list((_stamp_aligned(np.array(js_stamps, dtype=np.int64), np.array(js_logs, dtype=np.int64))
                       - t0) / 1e9)
    return s


# -- signal processing ---------------------------------------------------------------------------
def resample(t: np.ndarray, y: np.ndarray, hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation on a uniform grid (duplicate / unsorted times handled)."""
    order = np.argsort(t, kind="stable")
    t, y = t[order], y[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, y = t[keep], y[keep]
    if len(t) < 2:
        return t, y
    grid = np.arange(t[0], t[-1] + 0.5 / hz, 1.0 / hz)
    return grid, np.interp(grid, t, y)


def _savgol_kernels(win: int, order: int = 3) -> np.ndarray:
    """Savitzky–Golay convolution kernels (value, 1st, 2nd derivative per sample)."""
    half = win // 2
    x = np.arange(-half, half + 1, dtype=float)
    a = np.vander(x, order + 1, increasing=True)  # columns 1, x, x², x³
    pinv = np.linalg.pinv(a)  # rows: coefficients c0..c3 as weights on the window
    return np.stack([pinv[0], pinv[1], 2.0 * pinv[2]])


def derivatives(y: np.ndarray, hz: float, window_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smoothed y, ẏ, ÿ by a cubic Savitzky–Golay filter over ``window_s`` (numpy only).

    The ends are padded by point reflection (2 y0 − y[k]), which keeps slopes there.
    """
    n = len(y)
    if n < 3:
        return y.copy(), np.zeros(n), np.zeros(n)
    win = max(5, int(round(window_s * hz)) | 1)
    win = min(win, n if n % 2 == 1 else n - 1)
    if win < 5:
        d1 = np.gradient(y) * hz
        return y.copy(), d1, np.gradient(d1) * hz
    half = win // 2
    padded = np.concatenate([2 * y[0] - y[half:0:-1], y, 2 * y[-1] - y[-2:-half - 2:-1]])
    k = _savgol_kernels(win)
    out = [np.convolve(padded, kk[::-1], mode="valid") for kk in k]
    return out[0], out[1] * hz, out[2] * hz * hz


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index runs where mask is true."""
    if not len(mask):
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def find_mass_transfers(t: np.ndarray, beta_deg: np.ndarray, rate: np.ndarray, acc: np.ndarray,
                        cfg: AnalysisConfig, descending: bool = False) -> list[dict[str, float]]:
    """Mass transfers on a uniform grid (β in deg, rate deg/s, acc deg/s²). Climbing, one
    starts nose up (β ≥ ``mt_min_start``); ``descending``, the chassis tips further nose
    down over each nosing: one ends nose down (β ≤ -``mt_min_start``)."""
    hz = 1.0 / (t[1] - t[0]) if len(t) > 1 else cfg.resample_hz
    core = _runs(rate < -cfg.mt_rate_threshold)
    release = rate < -cfg.mt_rate_release
    spans: list[list[int]] = []
    for a, b in core:
        while a > 0 and release[a - 1]:
            a -= 1
        while b < len(rate) and release[b]:
            b += 1
        if spans and a - spans[-1][1] <= cfg.mt_merge_gap * hz:
            spans[-1][1] = max(spans[-1][1], b)
        else:
            spans.append([a, b])
    out = []
    for a, b in spans:
        b = min(b, len(t) - 1)
        if b <= a:
            continue
        seg = slice(a, b + 1)
        duration = float(t[b] - t[a])
        drop = float(beta_deg[a] - beta_deg[b])
        nose = beta_deg[b] > -cfg.mt_min_start if descending else beta_deg[a] < cfg.mt_min_start
        if duration < cfg.mt_min_duration or drop < cfg.mt_min_drop or nose:
            continue
        r, c = rate[seg], acc[seg]
        out.append({
            "start": float(t[a]), "end": float(t[b]), "duration": duration,
            "inclination_start": float(beta_deg[a]), "inclination_end": float(beta_deg[b]), "drop": drop,
            "max_inclination": float(np.max(beta_deg[seg])), "min_inclination": float(np.min(beta_deg[seg])),
            "max_rate": float(np.max(np.abs(r))), "mean_rate": float(np.mean(np.abs(r))),
            "max_acceleration": float(np.max(np.abs(c))), "mean_acceleration": float(np.mean(c)),
            "mean_abs_acceleration": float(np.mean(np.abs(c))),
        })
    return out


def _phases_from_climber(s: Series, end: float) -> list[dict[str, Any]]:
    """The phases of every engagement of the climber, from its states: climbing, A1 / A2 / A3
    in the thesis's sense of Fig. 3.19 (:func:`_climb_phases`); descending, D1 (to the top
    edge: APPROACH) and D2 (going down, to DONE or the fault); a turn around in place
    (TURNING) between them is a phase of its own."""
    if not s.climber:
        return []
    phases: list[dict[str, Any]] = []
    src = "stair_climber/state"
    starts = [i for i, c in enumerate(s.climber) if c[1] == 1 and (i == 0 or s.climber[i - 1][1] != 1)]
    bounds = [*starts, len(s.climber)]
    for k, first in enumerate(starts):
        seg = s.climber[first:bounds[k + 1]]
        seg_end = s.climber[bounds[k + 1]][0] if bounds[k + 1] < len(s.climber) else end
        times, states = [c[0] for c in seg], [c[1] for c in seg]
        if seg[0][5]:
            d1_end = next((times[i] for i, st in enumerate(states) if st != 1), seg_end)
            d2_end = next((times[i] for i, st in enumerate(states) if st in (4, 5) and times[i] >= d1_end), seg_end)
            phases.append({"name": "D1 top edge", "start": times[0], "end": d1_end, "source": src})
            if d2_end > d1_end:
                phases.append({"name": "D2 going down", "start": d1_end, "end": d2_end, "source": src})
        else:
            phases += _climb_phases(times, states, seg_end, src)
    turning = [c[0] for c in s.climber if c[1] == 6]
    if turning:
        after = next((c[0] for c in s.climber if c[0] > turning[-1]), end)
        phases.append({"name": "TA turn around", "start": turning[0], "end": after, "source": src})
    return sorted(phases, key=lambda ph: ph["start"])


def _climb_phases(times: list[float], states: list[int], end: float, src: str) -> list[dict[str, Any]]:
    """A1 until the climber first leaves APPROACH; A3 from its last entry into LAST_STEP that
    no INTERMEDIATE follows, to DONE (or the end); A2 in between. A climber that hesitates
    between INTERMEDIATE and LAST_STEP on the way up is thus read as still in A2."""
    a1_end = next((t for t, st in zip(times, states) if st in (2, 3, 4, 5)), end)
    done = next((t for t, st in zip(times, states) if st in (4, 5) and t >= a1_end), end)
    last2 = max((i for i, st in enumerate(states) if st == 2 and times[i] < done), default=None)
    a3 = [i for i, st in enumerate(states) if st == 3 and times[i] < done and (last2 is None or i > last2)]
    phases = [{"name": "A1 approach", "start": times[0], "end": a1_end, "source": src}]
    a3_start = times[a3[0]] if a3 else done
    if a3_start > a1_end:
        phases.append({"name": "A2 intermediate steps", "start": a1_end, "end": a3_start, "source": src})
    if a3:
        phases.append({"name": "A3 last step", "start": a3_start, "end": done, "source": src})
    return phases


def _descent_spans(s: Series, end: float) -> list[tuple[float, float]]:
    """(start, end) s of the climber's engagements to descend (its state's ``descending``)."""
    spans, cur = [], None
    for t, _st, eng, _n, _reason, down in s.climber:
        if eng and down and cur is None:
            cur = t
        elif cur is not None and not (eng and down):
            spans.append((cur, t))
            cur = None
    if cur is not None:
        spans.append((cur, end))
    return spans


def _within(tr: dict[str, float], spans: list[tuple[float, float]]) -> bool:
    mid = 0.5 * (tr["start"] + tr["end"])
    return any(a <= mid <= b for a, b in spans)


def _step_margin(s: Series, start: float, end: float) -> dict[str, float]:
    """The simulator's static stability margin (CoG projection to the support polygon's edge,
    m, > 0 inside) over a transfer: its minimum, and at the transfer's end; {} without it."""
    if not s.gt:
        return {}
    t = np.asarray(s.gt_t)
    m = np.asarray([g[10] for g in s.gt], dtype=float)
    m[m < -1.0e6] = np.nan  # published when the support polygon is degenerate
    sel = (t >= start) & (t <= end) & np.isfinite(m)
    if not sel.any():
        return {}
    return {"min_stability_margin": float(np.min(m[sel])), "end_stability_margin": float(m[sel][-1])}


def _phases_from_motion(t: np.ndarray, beta_deg: np.ndarray, mts: list[dict[str, float]],
                        cfg: AnalysisConfig) -> list[dict[str, Any]]:
    if not len(t) or not mts:
        return []
    n0 = max(1, int(0.5 * cfg.resample_hz))
    base = float(np.median(beta_deg[:n0]))
    away = np.flatnonzero(np.abs(beta_deg - base) > cfg.rise_threshold)
    a1_end = float(t[away[0]]) if len(away) else mts[0]["start"]
    a1_end = min(a1_end, mts[0]["start"])
    a3_start = mts[-2]["end"] if len(mts) >= 2 else a1_end
    phases = [{"name": "A1 approach", "start": max(0.0, float(t[0])), "end": a1_end, "source": "inclination"}]
    if len(mts) >= 2:
        phases.append({"name": "A2 intermediate steps", "start": a1_end, "end": a3_start, "source": "inclination"})
    phases.append({"name": "A3 last step", "start": a3_start, "end": mts[-1]["end"], "source": "inclination"})
    return phases


# -- report sections -----------------------------------------------------------------------------
def topic_health(s: Series, duration: float, cfg: AnalysisConfig) -> dict[str, Any]:
    out = {}
    for name, ts in s.topic_times.items():
        arr = (np.asarray(ts, dtype=np.int64) - s.start_ns) / 1e9
        item: dict[str, Any] = {"type": s.topic_types.get(name, ""), "count": int(len(arr))}
        if len(arr) >= 2:
            d = np.diff(np.sort(arr))
            med = float(np.median(d))
            limit = max(cfg.gap_factor * med, cfg.min_gap)
            gaps = np.flatnonzero(d > limit)
            item.update({
                "rate_hz": float((len(arr) - 1) / (arr[-1] - arr[0])) if arr[-1] > arr[0] else 0.0,
                "median_period": med, "max_gap": float(d.max()), "gap_threshold": limit,
                "gaps": int(len(gaps)),
                "largest_gaps": [{"at": float(np.sort(arr)[i]), "length": float(d[i])}
                                 for i in gaps[np.argsort(-d[gaps])][:5]],
            })
        out[name] = item
    return out


def _tension_section(s: Series, robot: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if s.js and robot is not None:
        arr = np.asarray(s.js, dtype=float)
        t = np.asarray(s.js_t)
        ok = np.isfinite(arr[:, 0]) & np.isfinite(arr[:, 1])
        if ok.any():
            per = np.full(len(arr), np.nan)
            per[ok] = hull_perimeter(robot, arr[ok, 0], arr[ok, 1])
            over = per > robot.track_max_length
            under = per < robot.track_min_length
            def spans(mask: np.ndarray) -> list[dict[str, float]]:
                return [{"start": float(t[a]), "end": float(t[min(b, len(t) - 1)])} for a, b in _runs(mask)]
            out["from_joint_states"] = {
                "perimeter_min": float(np.nanmin(per)), "perimeter_max": float(np.nanmax(per)),
                "limits": [robot.track_min_length, robot.track_max_length],
                "over_stretched": spans(over), "derailed": spans(under),
                "violations": len(_runs(over)) + len(_runs(under)),
                "worst_excess": float(max(np.nanmax(per) - robot.track_max_length,
                                          robot.track_min_length - np.nanmin(per), 0.0)),
            }
    if s.tension:
        v = [x[4] for x in s.tension]
        modes = sorted({x[1] for x in s.tension})
        out["servo"] = {
            "violations": int(max(v) - min(v)), "counter_last": int(v[-1]),
            "samples_at_track_limit": int(sum(1 for x in s.tension if x[2] & (64 | 128))),
            "modes": ["tensioned" if m == 1 else "relaxed" if m == 2 else str(m) for m in modes],
        }
    if s.tension_events:
        kinds = {1: "over_stretched", 2: "derailed", 3: "recovered"}
        counts: dict[str, int] = {}
        for _t, k, _p in s.tension_events:
            counts[kinds.get(k, str(k))] = counts.get(kinds.get(k, str(k)), 0) + 1
        out["simulator_events"] = counts
    out["total_violations"] = int(out.get("from_joint_states", {}).get("violations", 0)
                                  + out.get("servo", {}).get("violations", 0)
                                  + sum(v for k, v in out.get("simulator_events", {}).items() if k != "recovered"))
    return out


def _engagement(s: Series, end: float) -> dict[str, Any]:
    out: dict[str, Any] = {"commands_by_source": dict(s.commands)}
    if not s.climber:
        out["climber_recorded"] = False
        return out
    spans, cur, reasons = [], None, []
    names = {0: "disengaged", 1: "approach", 2: "intermediate", 3: "last_step", 4: "done", 5: "fault", 6: "turning"}
    states = []
    for t, st, eng, _n, reason, _down in s.climber:
        if not states or states[-1]["state"] != names.get(st, str(st)):
            states.append({"state": names.get(st, str(st)), "at": t})
        if eng and cur is None:
            cur = t
        elif not eng and cur is not None:
            spans.append({"start": cur, "end": t, "reason": reason})
            cur = None
        if reason and (not reasons or reasons[-1] != reason):
            reasons.append(reason)
    if cur is not None:
        spans.append({"start": cur, "end": end, "reason": "still engaged at the end"})
    out.update({"climber_recorded": True, "engaged_spans": spans,
                "engaged_time": float(sum(x["end"] - x["start"] for x in spans)),
                "states": states, "reasons": reasons, "faulted": any(x["state"] == "fault" for x in states)})
    return out


def _sensor_board(s: Series) -> dict[str, Any]:
    if not s.sensor_board:
        return {"recorded": False}
    first, last = s.sensor_board[0][1], s.sensor_board[-1][1]
    keys = ("frames_ok", "frames_rejected", "checksum_errors", "length_errors", "version_errors", "sequence_gaps",
            "bytes_discarded", "reconnects")
    return {"recorded": True, **{k: int(last[k] - first[k]) for k in keys},
            "rejected_fraction": float((last["frames_rejected"] - first["frames_rejected"])
                                       / max(1.0, last["frames_ok"] - first["frames_ok"]
                                             + last["frames_rejected"] - first["frames_rejected"])),
            "disconnected_samples": int(sum(1 for _t, b in s.sensor_board if not b["connected"])),
            "mean_frame_rate": float(np.mean([b["frame_rate"] for _t, b in s.sensor_board]))}


def planar_solid_cogs(robot: Any, x: np.ndarray, z: np.ndarray, beta: np.ndarray, theta: np.ndarray,
                      elongation: np.ndarray) -> np.ndarray:
    """Solid CoGs (N, 3 solids, xyz) in W for planar postures: b2p2_core.kinematics.planar_pose
    with the robot YAML's CoGs (equal to kinematics.solid_cogs to rounding, tested, and about a
    thousand times faster on long trajectories)."""
    cogs = (robot.chassis.cog, robot.front_solid.cog, robot.extension.cog)
    p = kin.planar_pose(x, z, beta, theta, elongation, robot.axle_1_2, *((c[0], c[2]) for c in cogs))
    out = np.empty((len(x), 3, 3))
    for i, ((cx, cz), c) in enumerate(zip((p.chassis, p.front, p.extension), cogs)):
        out[:, i, 0], out[:, i, 1], out[:, i, 2] = cx, c[1], cz
    return out


def cog_zmp(s: Series, robot: Any, cfg: AnalysisConfig) -> dict[str, Any] | None:
    """CoG and ZMP: horizontal distance ahead of axle 1 along the trajectory, m.

    Solid CoGs from the DH model (planar_solid_cogs ≡ kinematics.solid_cogs) on a
    ``cog_hz`` grid; their accelerations by the same Savitzky–Golay filter; the ZMP of
    b2p2_core.stability (3.30) written for the planar motion of a climb (rotation about
    the lateral axis only: Ḣ_y = −(I1 β̈ + (I2 + I3)(β̈ + θ̈))), vectorised. The ground
    height is the height of axle 1 minus the pulley radius.
    """
    if not s.js or not s.beta or robot is None:
        return None

    js = np.asarray(s.js, dtype=float)
    jt = np.asarray(s.js_t)
    ok = np.isfinite(js[:, 0]) & np.isfinite(js[:, 1])
    if ok.sum() < 5:
        return None
    tg, theta = resample(jt[ok], js[ok, 0], cfg.cog_hz)
    _, elong = resample(jt[ok], js[ok, 1], cfg.cog_hz)
    beta = np.interp(tg, np.asarray(s.beta_t), np.asarray(s.beta))
    if s.gt:
        g = np.asarray(s.gt, dtype=float)
        # the planar model's x is along the robot's heading: facing down a stair (yaw ~ pi)
        # the world's x runs backwards; integrate the displacement projected on the heading
        along = np.concatenate([[g[0, 0]], g[0, 0] + np.cumsum(
            np.diff(g[:, 0]) * np.cos(g[:-1, 8]) + np.diff(g[:, 7]) * np.sin(g[:-1, 8]))])
        gx = np.interp(tg, s.gt_t, along)
        gz = np.interp(tg, s.gt_t, g[:, 1])
        base_source = "sim/ground_truth"
    else:
        v = np.nan_to_num(0.5 * (js[:, 2] + js[:, 3])) * robot.pulley_radius
        vg = np.interp(tg, jt, v)
        dt = 1.0 / cfg.cog_hz
        gx = np.concatenate([[0.0], np.cumsum(vg[:-1] * np.cos(beta[:-1]) * dt)])
        gz = np.concatenate([[0.0], np.cumsum(vg[:-1] * np.sin(beta[:-1]) * dt)])
        base_source = "track odometry"
    m = np.array([robot.chassis.mass, robot.front_solid.mass, robot.extension.mass])
    G = planar_solid_cogs(robot, gx, gz, beta, theta, elong)  # (N, 3 solids, xyz)
    cog = (m[None, :, None] * G).sum(axis=1) / m.sum()
    out: dict[str, Any] = {"t": tg.tolist(), "cog_x": (cog[:, 0] - gx).tolist(), "base_source": base_source}
    if cfg.zmp and len(tg) >= 5:
        acc = np.empty_like(G)
        for i in range(3):
            for c in (0, 2):
                acc[:, i, c] = derivatives(G[:, i, c], cfg.cog_hz, cfg.smooth_window)[2]
        bdd = derivatives(beta, cfg.cog_hz, cfg.smooth_window)[2]
        tdd = derivatives(theta, cfg.cog_hz, cfg.smooth_window)[2]
        iyy = [robot.chassis.inertia[3], robot.front_solid.inertia[3], robot.extension.inertia[3]]
        hdot_y = -(iyy[0] * bdd + (iyy[1] + iyy[2]) * (bdd + tdd))
        h = gz - robot.pulley_radius
        fz = m[None, :] * (acc[:, :, 2] + GRAVITY)
        rz = fz.sum(axis=1)
        zx = ((G[:, :, 0] * fz).sum(axis=1) - (m[None, :] * (G[:, :, 2] - h[:, None]) * acc[:, :, 0]).sum(axis=1)
              - hdot_y) / np.where(rz > 1e-9, rz, np.nan)
        zrel = zx - gx
        diff = zrel - (cog[:, 0] - gx)
        out.update({"zmp_x": [None if not np.isfinite(v) else float(v) for v in zrel],
                    "mean_abs_gap": float(np.nanmean(np.abs(diff))),
                    "max_abs_gap": float(np.nanmax(np.abs(diff))),
                    "mean_abs_gap_percent_of_L1": float(100.0 * np.nanmean(np.abs(diff)) / robot.axle_1_2)})
    return out


def analyze(path: str | Path, cfg: AnalysisConfig | None = None, robot: Any = None) -> dict[str, Any]:
    """The analysis report of a bag (a JSON-serialisable dict, ``series`` for the plots)."""
    cfg = cfg or AnalysisConfig()
    reader = BagReader(path)
    if robot is None:
        robot = load_robot()
    s = collect(reader, cfg)
    duration = reader.duration_ns / 1e9
    report: dict[str, Any] = {"bag": str(reader.path), "duration": duration, "messages": reader.message_count,
                              "config": asdict(cfg), "inclination_source": s.beta_source}
    mts: list[dict[str, float]] = []
    grid = np.zeros(0)
    beta_s = rate = acc = np.zeros(0)
    if len(s.beta) >= 2:
        grid, b = resample(np.asarray(s.beta_t), np.asarray(s.beta) * DEG, cfg.resample_hz)
        beta_s, rate, acc = derivatives(b, cfg.resample_hz, cfg.smooth_window)
        mts = find_mass_transfers(grid, beta_s, rate, acc, cfg)
        report["inclination"] = {"max": float(beta_s.max()), "min": float(beta_s.min()),
                                 "max_rate": float(np.abs(rate).max()), "max_acceleration": float(np.abs(acc).max())}
    down = _descent_spans(s, duration)
    dts: list[dict[str, float]] = []
    if down and len(grid):
        dts = [d for d in find_mass_transfers(grid, beta_s, rate, acc, cfg, descending=True) if _within(d, down)]
        mts = [m for m in mts if not _within(m, down)]
    for tr in (*mts, *dts):
        tr.update(_step_margin(s, tr["start"], tr["end"]))
    report["mass_transfers"] = mts
    report["descent_transfers"] = dts
    phases = _phases_from_climber(s, duration) if s.climber else []
    if not phases:
        phases = _phases_from_motion(grid, beta_s, mts, cfg)
    for ph in phases:
        for key, trs in (("mass_transfers", mts), ("descent_transfers", dts)):
            ph[key] = [i for i, m in enumerate(trs) if ph["start"] <= 0.5 * (m["start"] + m["end"]) <= ph["end"]]
    report["phases"] = phases
    steps_sources = []
    if s.gt:
        steps_sources.append(("sim/ground_truth", int(max(g[5] for g in s.gt))))
    if s.climber:
        steps_sources.append(("stair_climber/state", int(max(c[3] for c in s.climber))))
    steps_sources.append(("mass transfers", len(mts)))
    report["steps_climbed"] = {"value": steps_sources[0][1], "source": steps_sources[0][0],
                               "all": dict(steps_sources)}
    if down:
        report["steps_descended"] = ({"value": int(max(g[9] for g in s.gt)), "source": "sim/ground_truth"} if s.gt
                                     else {"value": len(dts), "source": "descent transfers"})
    report["tipped_over"] = bool(s.gt and any(g[6] for g in s.gt))
    if mts:
        last = mts[-1]
        report["last_step"] = {k: last[k] for k in ("max_inclination", "max_rate", "mean_rate", "mean_acceleration",
                                                    "mean_abs_acceleration", "max_acceleration", "duration")}
    report["tension"] = _tension_section(s, robot)
    report["engagement"] = _engagement(s, duration)
    report["sensor_health"] = {"topics": topic_health(s, duration, cfg), "sensor_board": _sensor_board(s),
                               "decode_errors": s.decode_errors,
                               "recorder_lost_messages": json.loads(
                                   (reader.document or {}).get("custom_data", {}) and
                                   (reader.document or {}).get("custom_data", {}).get(
                                       "b2p2.recorder.lost_messages", "{}") or "{}")}
    cz = cog_zmp(s, robot, cfg)
    if cz is not None:
        report["cog_zmp"] = {k: v for k, v in cz.items() if k not in ("t", "cog_x", "zmp_x")}
    report["series"] = {"t": grid.tolist(), "inclination": beta_s.tolist(), "rate": rate.tolist(),
                        "acceleration": acc.tolist(), "cog_zmp": cz}
    return report


def write_report(report: dict[str, Any], path: str | Path, with_series: bool = False) -> Path:
    """JSON report (the plotted series are left out unless ``with_series``)."""
    out = {k: v for k, v in report.items() if with_series or k != "series"}
    p = Path(path)
    p.write_text(json.dumps(out, indent=2, default=float), encoding="utf-8")
    return p
