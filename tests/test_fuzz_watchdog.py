"""The fuzzers' watchdog stops a hang instead of letting it stall CI."""

from __future__ import annotations

import time

from tests.fuzzing import Hang, measure


def _spin() -> None:
    while True:
        pass


def test_a_hang_is_stopped_and_reported() -> None:
    for fn, args in ((time.sleep, (30,)), (_spin, ())):
        m = measure(fn, *args, watchdog=0.3)
        assert isinstance(m.error, Hang), m
        assert 0.25 < m.seconds < 3
    ok = measure(sum, [1, 2, 3], watchdog=0.3)
    assert ok.error is None and ok.result == 6
    time.sleep(0.5)  # disarmed: no alarm arrives after a run that finished
