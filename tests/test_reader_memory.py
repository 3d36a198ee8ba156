"""Every reader of the format table stays within the memory multiple docs/reliability.md states
(``benchmarks/bench_reader_memory.py``: peak RSS of ``cli.main`` in a child per byte of input,
over the same format's tiny input), on a mid-size generated input."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

import bench_reader_memory as bench  # noqa: E402  (after the path is set)


def test_every_format_of_the_table_is_measured_and_its_multiple_stated() -> None:
    from usd_artbody.formats.table import FORMATS

    assert {c.fmt for c in bench.CASES} == {f.name for f in FORMATS}
    assert set(bench.STATED) == {c.name for c in bench.CASES}
    doc = (REPO / "docs" / "reliability.md").read_text(encoding="utf-8")
    for name, multiple in bench.STATED.items():
        assert re.search(rf"\| `{re.escape(name)}` \| {multiple} \|", doc), name


@pytest.mark.slow
@pytest.mark.parametrize("case", bench.CASES, ids=lambda c: c.name)
def test_peak_memory_is_within_the_stated_multiple(case: bench.Case, tmp_path: Path) -> None:
    mib = bench.MID_MIB.get(case.name, 2.0)
    [(size, run, multiple)] = bench.measure_case(case, [mib], tmp_path)
    assert run.status == 0, run.stderr[-500:]
    assert size > mib * bench.MIB / 2
    assert 0 <= multiple <= bench.STATED[case.name], (case.name, size, run.peak)
