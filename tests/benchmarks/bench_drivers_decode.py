"""Throughput of the drivers' core: sensor-frame decoding, conversion, AT round trips.

    ./b2p2 bench drivers_decode
"""

from __future__ import annotations

import os
import random
import time

from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols import sensor_board as sb
from b2p2_core.protocols.motor_board_emulator import MotorBoardEmulator
from b2p2_core.sensors.board import SensorBoardConverter


def rate(n: int, dt: float) -> str:
    return f"{n / dt:10.0f}/s ({1e6 * dt / n:7.1f} us each)"


def main() -> int:
    rng = random.Random(1)
    enc = sb.SensorFrameEncoder()
    frames = [sb.SensorFrame(ir_front_mv=tuple(rng.randrange(300, 3000) for _ in range(4)),  # type: ignore[arg-type]
                             ir_lateral_mv=(800, 900), chassis_raw=(1100, 1000), front_raw=1200) for _ in range(2000)]
    clean = b"".join(enc.encode(f) for f in frames)
    noisy = bytearray()
    for f in frames:
        noisy += os.urandom(rng.randint(0, 40))
        noisy += enc.encode(f)
    for name, data in (("clean stream", clean), ("stream with 50% garbage", bytes(noisy))):
        dec = sb.FrameDecoder()
        t = time.perf_counter()
        n = sum(len(dec.feed(data[i:i + 256])) for i in range(0, len(data), 256))
        dt = time.perf_counter() - t
        print(f"decode {name:<26} {rate(n, dt)}   {len(data) / dt / 1e6:5.2f} MB/s  (board sends 100 frames/s)")
    conv = SensorBoardConverter.from_config({})
    dec = sb.FrameDecoder()
    out = dec.feed(clean)
    t = time.perf_counter()
    for f in out:
        conv.convert(f, 0.1, {"axle_2_3_min": 0.23, "pulley_radius": 0.06, "axle_1_2": 0.32, "support_x": 0.32})
    print(f"convert frame -> SI readings        {rate(len(out), time.perf_counter() - t)}")
    board = MotorBoardEmulator("left_track_joint")
    board.feed(mb.format_command("+EN", 1))
    lines = [mb.format_command("+VEL", rng.randint(-10**5, 10**5)) for _ in range(20000)]
    t = time.perf_counter()
    for line in lines:
        mb.ShortStatus.from_reply(mb.parse_reply(board.feed(line)))
    print(f"AT command -> emulator -> parsed reply {rate(len(lines), time.perf_counter() - t)} (driver: 4 x 100/s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
