"""mypy on the package, with the configuration in pyproject.toml ([tool.mypy]): the layers
hold their type annotations (issue 11)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def test_mypy_passes_on_the_package_and_catches_a_wrong_call(tmp_path: Path) -> None:
    """One mypy run (it takes a while) over the package and a file with one deliberate type
    error: the package has no errors, and the check is live (it finds the planted one)."""
    api = pytest.importorskip("mypy.api", reason="mypy is in the test extra: pip install mypy")
    bad = tmp_path / "bad_call.py"
    bad.write_text(
        "from usd_artbody.model.joint_types import dof_count\n\nn: str = dof_count('ball')\n"
    )
    stdout, stderr, status = api.run(
        [
            "--config-file",
            str(REPO / "pyproject.toml"),
            "--cache-dir",
            str(tmp_path / "mypy_cache"),
            str(REPO / "usd_artbody"),
            str(bad),
        ]
    )
    errors = [line for line in stdout.splitlines() if ": error:" in line]
    assert status == 1, stdout + stderr
    assert len(errors) == 1, "\n".join(errors)
    assert errors[0].startswith(f"{bad}:3: error: Incompatible types in assignment"), errors[0]
