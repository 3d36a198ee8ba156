"""artbody batch without Dask: the recipe, the plan (names, up to date), one input run on
this process by the worker function, the manifest's summary."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from tests.helpers import DATA
from usd_artbody.batch import plan, worker
from usd_artbody.batch.manifest import counts, summary
from usd_artbody.batch.recipe import load_recipe, parse_recipe
from usd_artbody.errors import InputError

MODELS = Path("/usr/share/inventor/data/models")
GOOD = """
inputs = ["lib/**/*.iv"]
steps = ["import {input}", "new-body --template human20", "bind", "check",
         "export-skel -o {out}/{stem}.skel.usda"]
"""


def _recipe(tmp_path: Path, text: str = GOOD):
    path = tmp_path / "recipe.toml"
    path.write_text(text, encoding="utf-8")
    return load_recipe(path)


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ('steps = ["check"]', "needs 'inputs'"),
        ('inputs = ["*.iv"]\nsteps = []', "'steps' is empty"),
        ('inputs = ["*.iv"]\nsteps = ["frobnicate"]', "step 1: unknown command 'frobnicate'"),
        ('inputs = ["*.iv"]\nsteps = ["check", "import {path}"]', "step 2: unknown field {path}"),
        ('inputs = ["*.iv"]\nsteps = ["check"]\nworkers = 3', "unknown key(s) workers"),
        ('inputs = ["*.iv"]\nsteps = ["check"]\nstage = "a/b.usda"', "'stage' is a file name"),
        ('inputs = ["*.iv"]\nsteps = ["check"]\nstage = "b.obj"', "must be a file name ending"),
        ('inputs = [1]\nsteps = ["check"]', "'inputs' must be a list of strings"),
        ("inputs = [", "not valid TOML"),
    ],
)
def test_bad_recipes_name_the_recipe_and_the_key(tmp_path: Path, text: str, says: str) -> None:
    with pytest.raises(InputError) as exc:
        parse_recipe(text, tmp_path / "r.toml")
    assert says in str(exc.value)
    assert str(exc.value).startswith(str(tmp_path / "r.toml"))


def test_names_follow_the_glob_and_stay_unique(tmp_path: Path) -> None:
    lib = tmp_path / "lib"
    (lib / "a").mkdir(parents=True)
    (lib / "b").mkdir()
    for rel in ("a/star.iv", "b/star.iv", "star.iv", "skip.iv"):
        (lib / rel).write_text("#Inventor V2.1 ascii\n")
    text = GOOD + 'exclude = ["lib/skip.iv"]\ninputs2 = 1\n'
    with pytest.raises(InputError):  # unknown key
        _recipe(tmp_path, text)
    recipe = _recipe(tmp_path, GOOD + 'exclude = ["lib/skip.iv"]\n')
    tasks = plan.make_tasks(recipe, tmp_path / "out")
    assert [t.name for t in tasks] == ["a__star", "b__star", "star"]
    assert [t.input for t in tasks] == [
        str((lib / r).resolve()) for r in ("a/star.iv", "b/star.iv", "star.iv")
    ]
    # two globs matching files of one name below their fixed parts: the second gets -2
    both = _recipe(tmp_path, GOOD.replace('"lib/**/*.iv"', '"lib/a/*.iv", "lib/b/*.iv"'))
    assert [t.name for t in plan.make_tasks(both, tmp_path / "o")] == ["star", "star-2"]
    values = tasks[0].values("/O")
    assert tasks[0].steps[4].format_map(values) == "export-skel -o /O/star.skel.usda"


def test_one_input_runs_atomically_and_is_then_up_to_date(tmp_path: Path) -> None:
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "king.iv").write_bytes((MODELS / "chess" / "king.iv").read_bytes())
    (lib / "broken.iv").write_bytes((DATA / "batch" / "truncated.iv").read_bytes())
    recipe = _recipe(tmp_path)
    out = tmp_path / "out"
    broken, king = plan.make_tasks(recipe, out)
    row = worker.run_input(king)
    assert row["status"] == "ok", row["error"]
    assert sorted(row["outputs"]) == [
        "king/artbody-batch.json",
        "king/king.skel.usda",
        "king/king.usda",
    ]
    assert [s["step"] for s in row["steps"]] == [1, 2, 3, 4, 5, "save"]
    assert row["check"] == [{"errors": 0, "warnings": 0, "issues": []}]
    # the report's counts are the bind step's own message's
    assert f"{row['binding']['pieces']} pieces" in row["steps"][2]["message"]
    assert str(out / "king" / "king.skel.usda") in row["steps"][4]["line"]
    assert not any(".partial" in s.get("line", "") for s in row["steps"])
    assert list((out / plan.PARTIAL).iterdir()) == []
    assert plan.up_to_date(king) is not None
    # an input touched after its outputs is no longer up to date; nor is one that lost a file
    time.sleep(0.01)
    os.utime(king.input)  # now: after the outputs
    assert plan.up_to_date(king) is None
    worker.run_input(king)
    assert plan.up_to_date(king) is not None
    (out / "king" / "king.skel.usda").unlink()
    assert plan.up_to_date(king) is None

    bad = worker.run_input(broken)
    assert bad["status"] == "failed"
    assert bad["error"].startswith(f"step 1: {broken.input}:byte 460: ")
    assert "\n" not in bad["error"]
    assert bad["outputs"] == [] and not (out / "broken").exists()
    assert list((out / plan.PARTIAL).iterdir()) == []
    assert plan.up_to_date(broken) is None


def test_summary_counts_slowest_and_failures() -> None:
    rows = [
        {"name": "a", "status": "ok", "seconds": 1.5, "error": None},
        {"name": "bb", "status": "failed", "seconds": 0.2, "error": "step 1: a.iv: bad"},
        {"name": "c", "status": "skipped", "seconds": 0.0, "error": None},
        {"name": "d", "status": "ok", "seconds": 3.0, "error": None},
    ]
    assert counts(rows) == {"ok": 2, "failed": 1, "skipped": 1, "interrupted": 0}
    text = summary(rows, 4.0, slowest=2).splitlines()
    assert text[0] == "4 input(s) in 4.0 s: 2 ok, 1 failed, 1 skipped"
    assert text[1:4] == ["slowest:", "      3.00 s  d", "      1.50 s  a"]
    assert text[4:] == ["failures:", "  bb  step 1: a.iv: bad"]
    json.dumps(rows)  # rows are plain JSON


def test_the_live_line_counts_and_estimates() -> None:
    import io

    from usd_artbody.batch.engine import Progress

    stream = io.StringIO()
    p = Progress(4, stream)
    p.show(2)
    assert stream.getvalue() == "\r0/4 done (0 failed), 2 running, ETA ?   "
    p.start -= 10.0  # 10 s ago
    p.done, p.failed = 1, 1
    p.show(2)
    line = stream.getvalue().split("\r")[-1]
    assert line.startswith("2/4 done (1 failed), 2 running, ETA ")
    eta = float(line.split("ETA ")[1].split(" s")[0])
    assert 9.5 <= eta <= 11  # 2 done in 10 s: 2 left take 10 s more
    p.close()
    assert stream.getvalue().endswith("\n")


def test_the_cli_says_in_one_line_what_is_wrong(tmp_path: Path, monkeypatch) -> None:
    import sys

    from tests.helpers import run_cli

    bad = tmp_path / "bad.toml"
    bad.write_text('inputs = ["*.iv"]\nsteps = ["bind --mode sideways"]\n')
    res = run_cli("batch", bad, "-o", tmp_path / "out")
    assert res.code == 1
    assert res.err.count("\n") == 1 and f"{bad}: step 1: " in res.err
    assert not (tmp_path / "out").exists()
    good = tmp_path / "recipe.toml"
    good.write_text(GOOD)
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "a.iv").write_text("#Inventor V2.1 ascii\n")
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if the extra were missing
    res = run_cli("batch", good, "-o", tmp_path / "out")
    assert res.code == 1
    assert res.err.strip().endswith('pip install "usd-artbody[batch]" (dask[distributed])')
    assert not (tmp_path / "out").exists()
    res = run_cli("batch", good, "-o", tmp_path / "out", "--workers", "0")
    assert res.code == 1 and "--workers must be >= 1" in res.err
