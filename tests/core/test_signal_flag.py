"""SignalFlag: a stop request set from a signal handler while the main thread waits on it."""

from __future__ import annotations

import os
import signal
import threading
import time

from b2p2_core.signal_flag import SignalFlag


def test_a_handler_sets_the_flag_the_main_thread_is_waiting_on():
    flag = SignalFlag()
    previous = signal.signal(signal.SIGUSR1, lambda *_: flag.set())
    try:
        # the handler runs in this (main) thread, inside wait(): with threading.Event it
        # would need the lock wait() may hold at that moment
        threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGUSR1)).start()
        t0 = time.monotonic()
        assert flag.wait(10.0) is True
        assert time.monotonic() - t0 < 5.0
        assert flag.is_set() and flag.wait(0.0)
    finally:
        signal.signal(signal.SIGUSR1, previous)
        flag.close()


def test_unset_wait_times_out_and_a_set_after_close_only_stores_the_bool():
    flag = SignalFlag()
    t0 = time.monotonic()
    assert flag.wait(0.05) is False and time.monotonic() - t0 >= 0.04
    flag.close()
    flag.set()
    assert flag.is_set() and flag.wait(1.0)
