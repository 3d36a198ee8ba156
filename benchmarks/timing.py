"""One way to time both sides of every benchmark: the same warm-up, the same number of runs,
the best and the median reported, and the machine stated.

Standard library only, so a peer that runs under another interpreter (Coin through Debian's
``/usr/bin/python3``, see ``coin_peer.py``) imports this same module and times itself the same
way, handing its :class:`Timing` back as JSON.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NoReturn

#: Runs per timing, full mode and ``--quick`` mode; warm-up runs before them (not counted).
REPEAT = 7
QUICK_REPEAT = 3
WARMUP = 1


@dataclass(frozen=True)
class Timing:
    """Wall-clock seconds of each timed run of one side of a benchmark."""

    runs: tuple[float, ...]

    @property
    def best(self) -> float:
        return min(self.runs)

    @property
    def median(self) -> float:
        return statistics.median(self.runs)

    def to_json(self) -> dict[str, Any]:
        return {"runs": list(self.runs)}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Timing:
        return cls(tuple(float(r) for r in data["runs"]))


def measure(
    fn: Callable[[], object],
    *,
    repeat: int = REPEAT,
    warmup: int = WARMUP,
    setup: Callable[[], object] | None = None,
) -> Timing:
    """Time ``fn()`` *repeat* times after *warmup* untimed calls.

    ``setup`` (untimed) runs before every call, warm-up included, for work that consumes its
    input (authoring into a fresh stage).
    """
    for _ in range(warmup):
        if setup is not None:
            setup()
        fn()
    runs = []
    for _ in range(repeat):
        if setup is not None:
            setup()
        start = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - start)
    return Timing(tuple(runs))


def repeats(quick: bool) -> int:
    """The number of timed runs for the mode."""
    return QUICK_REPEAT if quick else REPEAT


def machine() -> str:
    """One line naming the machine: cores, CPU model, load average, Python."""
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    py = ".".join(map(str, sys.version_info[:3]))
    return f"machine: {os.cpu_count()} cores, {model}, load average {load}, python {py}"


def pair(
    label: str,
    ours: Timing,
    peer: Timing,
    peer_name: str,
    *,
    per: float = 1.0,
    unit: str = "s",
    scale: float = 1.0,
) -> float:
    """Print both sides (best and median, in *unit* per *per* items) and the ratio of medians,
    peer / ours (above 1: ours is faster). Returns that ratio."""

    def fmt(t: Timing) -> str:
        return f"median {t.median / per * scale:10.3f} {unit}  best {t.best / per * scale:10.3f}"

    ratio = peer.median / ours.median
    print(f"{label}")
    print(f"    {'ours':18s}: {fmt(ours)}")
    print(f"    {peer_name:18s}: {fmt(peer)}")
    print(
        f"    ratio {peer_name}/ours: {ratio:.2f}x on the median, "
        f"{peer.best / ours.best:.2f}x on the best ({len(ours.runs)} runs each after "
        f"{WARMUP} warm-up)"
    )
    return ratio


def fail(message: str) -> NoReturn:
    """A benchmark's results disagree (or its peer is missing): one line, exit status 1."""
    print(f"FAIL {message}", file=sys.stderr)
    raise SystemExit(1)


def require(condition: bool, message: str) -> None:
    """:func:`fail` with *message* unless *condition* (unlike ``assert``, never optimised away)."""
    if not condition:
        fail(message)


def dump(data: dict[str, Any]) -> str:
    """JSON for a peer's report (timings via :meth:`Timing.to_json`)."""
    return json.dumps(data)
