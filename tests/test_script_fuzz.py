"""Mutated edit scripts (bytes flipped, cut, duplicated; words and lines replaced by nasty ones)
must run or stop with the project's own error naming the line: never another exception, a hang
(a deadline per script) or memory beyond a multiple of the input's size.

Seeds are real scripts: ``tests/data/scripts/*.artbody`` (joint edits, poses and keys, quoting,
geometry/binding/motion) and the guide's ``edits.artbody``; each runs on a fresh human20 stage,
as ``artbody run`` does. The longer run is ``benchmarks/fuzz.py``.
"""

from __future__ import annotations

from datetime import timedelta
from pathlib import Path

import pytest

from tests.fuzzing import (
    ScriptRunner,
    measure,
    memory_bound,
    mutate_script,
    script_seeds,
    script_workspace,
)
from usd_artbody.errors import ArtBodyError, InputError
from usd_artbody.frontends.script import ScriptError

pytest.importorskip("hypothesis", reason="hypothesis is a test dependency: pip install -e .[test]")
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

SETTINGS = settings(
    max_examples=100,
    deadline=timedelta(seconds=10),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=True,
    database=None,
)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    return script_workspace(tmp_path_factory.mktemp("scripts"))


@pytest.fixture(scope="module")
def runner() -> ScriptRunner:
    return ScriptRunner()


def test_seeds_run_cleanly(workspace, runner, monkeypatch):
    monkeypatch.chdir(workspace)
    for name, text in script_seeds().items():
        m = measure(runner, text.encode("utf-8"), name)
        assert m.error is None, f"{name}: {m.error}"
        assert m.result >= 5, name


@pytest.mark.slow
def test_mutated_scripts_give_only_our_errors(workspace, runner, monkeypatch):
    monkeypatch.chdir(workspace)
    seeds = script_seeds()

    @SETTINGS
    @given(st.data())
    def check(data) -> None:
        text = seeds[data.draw(st.sampled_from(sorted(seeds)))]
        script = mutate_script(
            text,
            lambda seq: data.draw(st.sampled_from(seq)),
            lambda a, b: data.draw(st.integers(a, b)),
        )
        m = measure(runner, script, "m.artbody")
        if m.error is not None:
            if not isinstance(m.error, ArtBodyError):
                raise m.error
            assert "\n" not in str(m.error).strip(), repr(str(m.error))
            # Unreadable bytes are the file's error; everything else names the line.
            assert isinstance(m.error, (ScriptError, InputError)), repr(m.error)
            if isinstance(m.error, ScriptError):
                assert str(m.error).startswith("m.artbody:line "), str(m.error)
        size = len(script) + runner.stage_size
        assert m.peak <= memory_bound(size), (m.peak, size)

    check()


def test_a_nul_in_any_file_name_is_our_error(workspace, runner, monkeypatch):
    """Found by the fuzzer: ``motion FILE`` with a NUL in FILE raised ValueError. Every path
    param of every command now refuses it (``Editor.run``), as does every output."""
    from usd_artbody.commands import all_commands
    from usd_artbody.frontends.script import format_command

    monkeypatch.chdir(workspace)
    checked = 0
    for cmd in all_commands():
        for p in cmd.params:
            if p.kind != "path":
                continue
            params = {q.name: ("#3" if q.kind == "joint" else None) for q in cmd.params}
            params.update(
                {q.name: "in/tetra.off" for q in cmd.params if q.positional and q.kind == "path"}
            )
            if cmd.name == "motion":
                params["file"] = "in/clip.bvh"
            params[p.name] = "a\0b.json"
            line = format_command(cmd.name, params)
            m = measure(runner, (line + "\n").encode(), "nul.artbody")
            assert isinstance(m.error, ScriptError), (line, m.error)
            assert "cannot hold a NUL character" in str(m.error), (line, str(m.error))
            checked += 1
    assert checked >= 8
