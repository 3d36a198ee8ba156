"""Mutated inputs of every reader, and mutated edit scripts, through the real entry point:
``usd_artbody.frontends.cli.main`` in a child process per input with a wall-clock limit. Each
ends with exit 0 or 1, without a traceback, within the limit, and leaves nothing when it fails.
(A longer run: ``python benchmarks/fuzz.py --cli``.)"""

from __future__ import annotations

from pathlib import Path

from tests.fuzzing import CliOutcome, cli_seeds, fuzz_cli, human_stage, run_cli_input

CI_INPUTS = 26
"""Every seed once (~15 s on two busy cores); ``benchmarks/fuzz.py --cli`` runs more."""


def test_mutated_inputs_through_the_cli_end_cleanly() -> None:
    outcomes = fuzz_cli(CI_INPUTS, seed=12)
    assert len(outcomes) == CI_INPUTS
    problems = [f"{o.label}: {o.problem()}" for o in outcomes if o.problem()]
    assert problems == []
    assert {o.label.split()[0] for o in outcomes} == {"import", "new", "run"}
    assert all(o.code == 0 for o in outcomes if o.left)  # what wrote output succeeded
    assert any(o.code == 1 for o in outcomes) and any(o.code == 0 for o in outcomes)


def test_the_seeds_cover_every_reader_of_the_format_table() -> None:
    from usd_artbody.formats.table import FORMATS

    suffixes = {Path(s.name).suffix for s in cli_seeds() if s.command != "run"}
    for fmt in FORMATS:
        if fmt.reads - {"weights"}:
            assert suffixes & set(fmt.extensions), fmt.name


def test_a_child_over_the_limit_is_killed_and_reported(tmp_path: Path) -> None:
    seed = next(s for s in cli_seeds() if s.name == "groups.obj")
    o = run_cli_input(seed, seed.data, tmp_path / "a", human_stage(tmp_path), seconds=0.05)
    assert o.code is None and o.seconds < 5
    assert (o.problem() or "").startswith("hang")


def test_what_counts_as_a_problem() -> None:
    def out(code: int | None, stderr: str = "", left: list[str] | None = None) -> CliOutcome:
        return CliOutcome("x", code, 1.0, stderr, left or [])

    assert out(0, left=["out.usda"]).problem() is None
    assert out(1, "artbody import: error: bad").problem() is None
    assert "exit 3" in (out(3).problem() or "")
    assert "traceback" in (out(1, "Traceback (most recent call last):\n").problem() or "")
    assert "left" in (out(1, left=["out.usda"]).problem() or "")
