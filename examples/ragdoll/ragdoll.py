"""The demo's human dropped as a ragdoll under MuJoCo: ``python examples/ragdoll/ragdoll.py DIR``
after ``artbody demo -o DIR`` writes ``DIR/ragdoll.gif`` and ``DIR/demo_ragdoll.usda``.

MuJoCo is a consumer in its own venv, never a dependency (``$ARTBODY_MUJOCO_PYTHON``, default
``.venvs/mujoco/bin/python`` in the checkout; ``python -m venv .venvs/mujoco &&
.venvs/mujoco/bin/pip install "mujoco[usd]==4.0.0"``). ``mujoco_side.py`` runs there: MuJoCo's
own USD importer loads ``demo_physics.usda``, a floor goes under the feet, 2 s are simulated;
the body poses come back as time samples and our renderer draws them. Without MuJoCo, one line
says why and the exit status is 1. This runs a program, so it lives here, not in the package.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ENV = "ARTBODY_MUJOCO_PYTHON"


def mujoco_python() -> tuple[Path | None, str]:
    """The MuJoCo venv's interpreter and "", or None and why there is none."""
    path = Path(os.environ.get(ENV) or HERE.parents[1] / ".venvs" / "mujoco" / "bin" / "python")
    if not path.is_file():
        return None, f"no MuJoCo venv at {path}"
    r = subprocess.run([str(path), "-c", "import mujoco"], capture_output=True, timeout=120)
    if r.returncode != 0:
        return None, f"{path} cannot import mujoco"
    return path, ""


def simulate(physics: Path, python: Path, seconds: float = 2.0, fps: float = 24.0) -> dict:
    """Run ``mujoco_side.py`` on *physics*: every body prim's world matrix per frame."""
    with tempfile.TemporaryDirectory() as tmp:
        req = Path(tmp) / "request.json"
        req.write_text(json.dumps({"usda": str(physics.resolve()), "seconds": seconds, "fps": fps}))
        r = subprocess.run(
            [str(python), str(HERE / "mujoco_side.py"), str(req)],
            capture_output=True,
            text=True,
            timeout=600,
        )
    if r.returncode != 0 or not r.stdout.strip():
        raise RuntimeError(f"MuJoCo failed: {(r.stderr.strip().splitlines() or ['?'])[-1]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(folder: str) -> int:
    from usd_artbody.frontends.demo import ragdoll_gif

    python, why = mujoco_python()
    if python is None:
        print(f"ragdoll: skipped: {why} (set {ENV})", file=sys.stderr)
        return 1
    physics = Path(folder) / "demo_physics.usda"
    sim = simulate(physics, python)
    print(ragdoll_gif(physics, sim, Path(folder) / "ragdoll.gif"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "artbody_demo"))
