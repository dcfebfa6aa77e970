"""Fuzzing the motor driver's reply path (host side of the AT protocol, no ROS, no pty).

What motor_driver runs for each board: MotorBoardClient (LineSplitter(keep_tail) ->
parse_reply -> find_replies) under MotorChannel. A scripted transport with a virtual
clock plays a real MotorBoardEmulator's replies, each preceded by line damage
(drivers_fakes.motor_garbage: random bytes, high-bit bytes, replies re-sampled at a wrong
baud rate, truncated replies, wrong checksums, bursts of late replies, NUL/CR/LF storms,
over-long lines, +ERR:? complaints, single-byte mutations), delivered in random chunk
sizes. Seeded; the whole file runs in a few seconds.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import pytest

from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols.motor_board_client import BoardTimeout, ClientStats, MotorBoardClient
from b2p2_core.protocols.motor_board_emulator import MotorBoardEmulator
from b2p2_core.protocols.motor_link import JointCommand, MotorChannel

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros"))  # the shared fakes (ROS-free)
from drivers_fakes import MOTOR_GARBAGE_KINDS, motor_garbage, uart_resample  # noqa: E402

BYTE_TIME = 10 / mb.BAUD_RATE     # s per 8N1 byte
TIMEOUT = 1.0                     # s (virtual): the longest damage (4 x 2000 bytes) fits, timing is not tested here
REJECTED_KINDS = {"random", "high_bit", "wrong_baud", "truncated", "bad_checksum", "nul_crlf_storm", "overlong",
                  "board_err", "mutated"}


class ScriptedLine:
    """A serial port seen from the host: ``answer(command) -> bytes`` is queued on each write
    and read back in random chunks. Virtual clock: the bytes' time on the line at 115200
    baud, 20 us per read, the read timeout (5 ms) on an empty one. ``reset_input_buffer`` drops what is queued (like tcflush)."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.t = 0.0
        self.queue = bytearray()
        self.answer = lambda cmd: b""
        self.writes: list[bytes] = []
        self.max_chunk = 256
        # the SerialLink surface MotorChannel uses
        self.port = "/dev/fuzz"
        self.connected = True
        self.last_error = ""
        self.reconnects = 0

    def clock(self) -> float:
        return self.t

    def write(self, data: bytes) -> bool:
        self.writes.append(bytes(data))
        self.queue += self.answer(bytes(data))
        return True

    def read(self, size: int = 1) -> bytes:
        self.t += 2e-5
        if not self.queue:
            self.t += 0.005
            return b""
        n = self.rng.randint(1, min(size, self.max_chunk, len(self.queue)))
        out = bytes(self.queue[:n])
        del self.queue[:n]
        self.t += n * BYTE_TIME
        return out

    def reset_input_buffer(self) -> None:
        self.queue.clear()

    def ensure_open(self) -> bool:
        return True

    def target_changed(self) -> bool:
        return False

    def close(self, error: str = "") -> None:
        pass


def _stale_factory(rng: random.Random, want: str):
    """Well-formed late replies to other commands than ``want`` (bursts)."""
    pool = [mb.seal(f"+ENC:{rng.randrange(-10**6, 10**6)},{rng.randrange(-999, 999)}", b"\r\n"),
            mb.seal("+FLT:0", b"\r\n"), mb.seal("+WDT:250", b"\r\n"), mb.seal("+HOLD:5,0,0", b"\r\n"),
            mb.seal("+ID:front_joint,1.0", b"\r\n"), mb.seal("OK", b"\r\n")]
    pool = [p for p in pool if mb.parse_reply(p).keyword != want]
    return lambda: pool[rng.randrange(len(pool))]


COMMANDS = [("+ENC?",), ("+STA?",), ("+VEL", 1200), ("+POS", -3000, 400), ("+HOLD",), ("+EN", 1), ("I",), ("",),
            ("+FLT?",), ("+WDT", 250)]


def test_client_fuzz_thousands_of_damaged_reply_streams():
    """4000 commands, each answered by 0..4 chunks of damage + the board's valid reply (5 %:
    damage only, on every attempt). Never raises anything but BoardTimeout on those 5 %;
    every other command gets exactly its own reply (nonce in the encoder count); every
    damaged line is counted; the line buffer stays within MAX_LINE; stale replies skipped."""
    rng = random.Random(20261213)
    line = ScriptedLine(rng)
    c = MotorBoardClient(line, timeout=TIMEOUT, retries=2, clock=line.clock)
    board = MotorBoardEmulator("left_track_joint")
    board.feed(mb.format_command("+EN", 1))
    kinds_seen: dict[str, int] = {k: 0 for k in MOTOR_GARBAGE_KINDS}
    timeouts_expected = 0
    recovered_glued = 0
    prev_lost = False
    for trial in range(4000):
        cmd = COMMANDS[trial % len(COMMANDS)]
        want = MotorBoardClient._keyword(cmd[0])
        nonce = 1_000_000 + trial * 37
        board.state.position = nonce
        board.state.faults = 0
        lost = rng.random() < 0.05
        kinds = [rng.choice(MOTOR_GARBAGE_KINDS) for _ in range(rng.randint(0 if not lost else 1, 4))]
        stale = _stale_factory(rng, want)
        line.max_chunk = rng.choice([1, 7, 64, 256])

        calls = [0]

        def answer(data: bytes, kinds=kinds, lost=lost, stale=stale, calls=calls) -> bytes:
            reply = board.feed(data)
            assert reply and mb.parse_reply(reply).keyword == want, reply   # the emulator understood us
            calls[0] += 1
            if calls[0] > 1 and "board_err" in kinds and not lost:
                return reply      # after a +ERR:? the command is re-sent (the grace may be too short)
            junk = b"".join(motor_garbage(rng, k, reply, stale) for k in kinds)
            return junk if lost else junk + reply

        line.answer = answer
        for k in kinds:
            kinds_seen[k] += 1
        before = ClientStats(**c.stats.__dict__)
        if lost:
            timeouts_expected += 1
            with pytest.raises(BoardTimeout):
                c.command(*cmd)
            assert c.stats.timeouts - before.timeouts == c.retries + 1
            line.queue.clear()
        else:
            r = c.command(*cmd)                       # a BoardError here would be a bug (none is sent)
            assert r.keyword == want, (trial, kinds, r)
            if want in ("ENC", "STA", "VEL", "POS", "HOLD", "EN"):
                pos = r.fields[2] if want == "STA" else r.fields[0]
                assert int(pos) == nonce, (trial, kinds, r)   # its own reply, not a stale or damaged one
            if not any(k == "board_err" for k in kinds):
                assert c.stats.timeouts == before.timeouts, (trial, kinds)   # found without a retry
            if kinds and kinds[-1] in ("random", "high_bit", "truncated", "overlong") and \
                    c.stats.recovered > before.recovered:
                recovered_glued += 1
        assert c._lines.pending <= mb.MAX_LINE
        junk_kinds = [k for k in kinds if k in REJECTED_KINDS]
        if junk_kinds and any(k not in ("nul_crlf_storm",) for k in junk_kinds):
            assert c.stats.errors > before.errors, (trial, kinds)
        if not kinds and not prev_lost:   # (a lost answer's unfinished last line is glued to the next reply)
            assert c.stats.errors == before.errors and c.stats.stale == before.stale
        if "burst" in kinds and not lost:
            assert c.stats.stale > before.stale
        prev_lost = lost
    print(f"client fuzz: {c.stats}, {timeouts_expected} commands answered by garbage only, "
          f"{recovered_glued} replies recovered from behind unterminated garbage")
    assert min(kinds_seen.values()) > 500                         # every kind of damage exercised a lot
    assert c.stats.timeouts >= timeouts_expected * 3
    assert c.stats.recovered > 300 and recovered_glued > 100      # replies glued to garbage were found
    assert c.stats.overlong > 100
    assert c.stats.commands == 4000


def test_find_replies_and_tail_keeping_splitter():
    good = mb.seal("+VEL:12,-3,0", b"")
    assert [r.fields for r in mb.find_replies(b"\x00\xfe\x80" + good)] == [("12", "-3", "0")]
    assert [r.keyword for r in mb.find_replies(b"+VEL:1,2" + good + b"\x00+xx")] == ["VEL"]
    assert mb.find_replies(good[:-2] + b"%02X" % (mb.checksum(good[:-3]) ^ 1)) == []
    assert [r.keyword for r in mb.find_replies(b"zz" + mb.seal("OK", b""))] == ["OK"]
    assert mb.find_replies(b"+VEL:12,-3,0*00") == []
    # two identical fragments cancel in the XOR checksum: the strict reply syntax refuses the line
    glued = b"+FLT:+FLT:" + mb.seal("+ERR:?,1", b"")
    assert mb.checksum(glued[:-3]) == mb.checksum(b"+ERR:?,1")
    with pytest.raises(mb.ProtocolError):
        mb.parse_reply(glued)
    assert [(r.keyword, r.fields) for r in mb.find_replies(glued)] == [("ERR", ("?", "1"))]
    keep = mb.LineSplitter(keep_tail=True)
    drop = mb.LineSplitter()
    blob = bytes(random.Random(1).choice(b"\x00\x80\xfe\xe0") for _ in range(5000)) + good + b"\r\n"
    for sp in (keep, drop):
        out = [ln for i in range(0, len(blob), 100) for ln in sp.feed(blob[i:i + 100])]
        assert sp.pending == 0 and sp.overlong == 1
        assert len(out) == (1 if sp is keep else 0)
    assert len(out := keep.feed(b"x" * 300 + good + b"\n" + good + b"\r")) == 2 and out[1] == good
    assert mb.find_replies(out[0])[0].fields == ("12", "-3", "0") and len(out[0]) == mb.MAX_LINE


def test_wrong_baud_replies_never_decode():
    """Replies sent at another baud rate and read at 115200 are noise: nothing accepted, all counted."""
    rng = random.Random(5)
    board = MotorBoardEmulator("front_joint")
    replies = b"".join(board.feed(mb.format_command(*c)) for c in COMMANDS * 3)
    assert uart_resample(replies, mb.BAUD_RATE, mb.BAUD_RATE) == replies     # the model is exact at the right rate
    for tx in (1200, 2400, 9600, 19200, 38400, 57600, 230400, 460800, 921600):
        noise = uart_resample(replies, tx, mb.BAUD_RATE, rng.random())
        sp = mb.LineSplitter(keep_tail=True)
        lines = sp.feed(noise) + sp.feed(b"\r")
        assert not any(mb.find_replies(ln) for ln in lines), tx
        for ln in lines:
            with pytest.raises(mb.ProtocolError):
                mb.parse_reply(ln)


def test_channel_fuzz_cycles_never_raise_and_track_the_board():
    """2000 MotorChannel cycles (what each motor_driver thread runs) over damaged replies, 4 %
    of them well sealed but malformed (a firmware bug), 4 % lost: cycle() never raises, the
    feedback follows the board exactly whenever the cycle got its replies, the board stays
    in service (one lost cycle < lost_after), every kind of rejection is counted."""
    rng = random.Random(77)
    line = ScriptedLine(rng)
    k = mb.DEFAULT_COUNTS_PER_UNIT["front_joint"]
    ch = MotorChannel("front_joint", "/dev/fuzz", clock=line.clock, reply_timeout=TIMEOUT, retries=2, lost_after=3)
    ch.link = line                                  # the scripted line instead of a pyserial port
    ch.client = MotorBoardClient(line, timeout=TIMEOUT, retries=2, clock=line.clock)
    board = MotorBoardEmulator("front_joint", clock=line.clock)
    state = {"mode": "damage"}

    def answer(data: bytes) -> bytes:
        reply = board.feed(data)
        if not reply:
            return b""
        kw = mb.parse_reply(reply).keyword
        others = [r for r in (mb.seal("+FLT:0", b"\r\n"), mb.seal("+ENC:1,2", b"\r\n"), mb.seal("+WDT:9", b"\r\n"))
                  if mb.parse_reply(r).keyword != kw]
        junk = b"".join(motor_garbage(rng, rng.choice(MOTOR_GARBAGE_KINDS), reply,
                                      lambda: others[rng.randrange(len(others))]) for _ in range(rng.randint(0, 3)))
        u = rng.random()
        if state["mode"] == "damage" and u < 0.04 and kw != "ID":
            return junk + mb.seal(f"+{kw}:x,,zz" if kw != "OK" else "+OK:?", b"\r\n")
        if state["mode"] == "damage" and u < 0.08:
            return junk
        return junk + reply

    line.answer = answer
    modes = [(mb.MODE_POSITION, 0.4), (mb.MODE_VELOCITY, -0.2), (mb.MODE_HOLD, 0.0), (mb.MODE_DISABLED, 0.0)]
    checked = 0
    for i in range(2000):
        board.state.position = rng.randrange(-10**6, 10**6)
        board.state.velocity = rng.randrange(-5000, 5000)
        mode, sp = modes[(i // 50) % len(modes)]
        t0, e0 = ch.fb.stamp, ch.client.stats.timeouts + ch.malformed_replies + ch.board_errors
        ch.cycle(JointCommand(mode, sp))              # must not raise
        assert ch.internal_errors == 0, ch.fb.last_error
        assert ch.client._lines.pending <= mb.MAX_LINE
        clean = ch.client.stats.timeouts + ch.malformed_replies + ch.board_errors == e0
        if clean and ch.fb.stamp > t0:
            assert ch.fb.position == pytest.approx(board.state.position / k, abs=1e-12)
            assert ch.fb.velocity == pytest.approx(board.state.velocity / k, abs=1e-12)
            checked += 1
        if mode != mb.MODE_DISABLED and clean:
            assert board.state.mode == mode
        line.queue.clear()
    s = ch.client.stats
    assert checked > 1000
    assert ch.malformed_replies > 20 and s.errors > 1000 and s.recovered > 200 and s.stale > 100
    assert s.timeouts > 50 and ch.link.reconnects == 0
    # the damage stops: every cycle clean and current
    state["mode"] = "clean"
    rng_clean = random.Random(3)
    for _ in range(50):
        board.state.position = rng_clean.randrange(-10**6, 10**6)
        e0 = (s.errors, s.timeouts, ch.malformed_replies)
        line.answer = lambda data: board.feed(data)
        ch.cycle(JointCommand(mb.MODE_VELOCITY, 0.1))
        assert (s.errors, s.timeouts, ch.malformed_replies) == e0
        assert ch.fb.connected and ch.fb.position == pytest.approx(board.state.position / k, abs=1e-12)
        assert board.state.mode == mb.MODE_VELOCITY and board.state.setpoint == round(0.1 * k)
