"""The README's first set-up command, as a new user runs it: in a fresh virtual environment (no
packages of this one), from a copy of the repository, `pip install ".[render]" && artbody demo`
installs everything the main job needs and runs it; then every command of the README's tours
runs with what that install brought (issue 13: "a fresh pip install then every command of the
README runs"). CI's own run of the README's *test* command is `.ci/run` itself."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import venv
from pathlib import Path

import pytest

from tests.helpers import REPO


def _sh_blocks(heading: str) -> list[str]:
    text = (REPO / "README.md").read_text()
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return re.findall(r"```sh\n(.*?)```", text[start:end], flags=re.S)


def _copy_tracked(dst: Path) -> None:
    """The repository as a fresh clone has it: the files git tracks (and new ones it would)."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        check=True,
    ).stdout.split(b"\0")
    for rel in filter(None, listed):
        src = REPO / os.fsdecode(rel)
        if src.is_file() and not src.is_symlink():
            (dst / os.fsdecode(rel)).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / os.fsdecode(rel))


@pytest.mark.slow
def test_readme_main_job_in_a_fresh_environment(tmp_path: Path) -> None:
    main_job = _sh_blocks("## Set-up: two commands")[0].strip()
    assert main_job == 'pip install ".[render]" && artbody demo', main_job
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True, system_site_packages=False).create(env_dir)
    bin_dir = env_dir / "bin"
    src = tmp_path / "src"
    _copy_tracked(src)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PXR_PLUGINPATH_NAME")}
    env.update(PATH=f"{bin_dir}:{env['PATH']}", VIRTUAL_ENV=str(env_dir), MPLBACKEND="Agg")
    r = subprocess.run(
        ["bash", "-e", "-c", main_job],
        cwd=src,
        env=env,
        capture_output=True,
        text=True,
        timeout=1500,
    )
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    demo = src / "artbody_demo"
    for name in ("demo.usda", "demo.usdz", "mannequin.usda", "demo.png"):
        assert (demo / name).stat().st_size > 0, name
    # The installed artbody is the venv's, not this environment's, and it validates its demo.
    where = subprocess.run(
        [bin_dir / "python", "-c", "import usd_artbody, sys; print(usd_artbody.__file__)"],
        env=env,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert where.stdout.startswith(str(env_dir)), where
    check = subprocess.run(
        [bin_dir / "artbody", "check", demo / "demo.usda"], env=env, capture_output=True, text=True
    )
    assert check.returncode == 0, (check.stdout, check.stderr)
    # Every command of the README's tours, with only what the install brought.
    if not Path("/usr/share/inventor/data/models/robots/robotcop.iv").is_file():
        pytest.fail("inventor-data is not installed (apt-get install inventor-data)")
    work = tmp_path / "tour"
    work.mkdir()
    (work / "examples").symlink_to(src / "examples")
    for block in _sh_blocks("## A short tour"):
        r = subprocess.run(
            ["bash", "-e", "-c", block], cwd=work, env=env, capture_output=True, text=True
        )
        assert r.returncode == 0, (block, r.stdout[-2000:], r.stderr[-2000:])
