"""docs/guide.md stays true: every command sequence in it runs, top to bottom, in one empty
folder (holding the repository's ``examples/``), and gives what the guide says.

How each code block of the guide runs:

- ```` ```sh ````: with bash (``set -euo pipefail``) in a subprocess, the environment's
  ``artbody`` first on PATH. usd-core has no usdview: a ``usdview STAGE`` line records the
  stage and the ``PXR_PLUGINPATH_NAME`` it was started with, and the test opens that stage in
  the stand-in usdview host (``tests/usdview_standin/``) with the plugins from those folders.
- ```` ```python ````: with this Python in a subprocess.
- a block after ``<!-- file: NAME -->`` (a skeleton file, an edit script): written to NAME.
- ```` ```text ```` starting ``$ artbody shell STAGE``: a shell transcript. The shell gets the
  lines typed after each prompt on its input stream; what it prints (banner, prompts, results)
  must be what the transcript shows (an output line ending ``...`` matches any rest of line).
- a table after ``<!-- usdview: STAGE -->``: usdview steps. Each row selects joints and sets the
  frame, clicks its ArtBody menu item in the stand-in host and fills in the dialog; the fields
  the row lists must be the dialog's (in order, ``*`` marking the required ones).

Any other code block fails the test: a new block must be run here or declared a file.
"""

from __future__ import annotations

import io
import os
import re
import shlex
import subprocess
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from tests import usdview_standin
from tests.helpers import REPO, run_cli
from usd_artbody.kinematics.rig import Rig, read_local
from usd_artbody.model import schema as S
from usd_artbody.model.body import Body
from usd_artbody.stage.authoring import has_api
from usd_artbody.stage.validation import validate

GUIDE = REPO / "docs" / "guide.md"
ROBOTCOP = Path("/usr/share/inventor/data/models/robots/robotcop.iv")
PROMPT = re.compile(r"^(\S+\*? @\S+> )(.*)$")
USDVIEW_STUB = """
usdview() {  # usd-core has no usdview: the test opens the stage in the stand-in host
    test -f "$1" || { echo "usdview: no such file: $1" >&2; return 1; }
    printf '%s\\t%s\\n' "$1" "${PXR_PLUGINPATH_NAME:-}" >> "$USDVIEW_CALLS"
}
"""


@dataclass
class Block:
    line: int  # 1-based line of the opening fence (or of the table's first row)
    lang: str
    text: str
    directive: str = ""
    rows: list[list[str]] = field(default_factory=list)
    section: str = ""  # the '## ' heading it is under


def parse_guide(text: str) -> list[Block]:
    """The code blocks and directive-marked tables of a Markdown text, in order."""
    lines = text.splitlines()
    out: list[Block] = []
    directive = ""
    section = ""
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("## "):
            section = ln[3:].strip()
        m = re.fullmatch(r"<!--\s*(.*?)\s*-->", ln.strip())
        if m:
            directive = m.group(1)
            i += 1
            continue
        if ln.startswith("```"):
            lang = ln[3:].strip()
            j = i + 1
            while not lines[j].startswith("```"):
                j += 1
            text = "\n".join(lines[i + 1 : j]) + "\n"
            out.append(Block(i + 1, lang, text, directive, section=section))
            directive = ""
            i = j + 1
            continue
        if ln.startswith("|") and directive.startswith("usdview:"):
            j = i
            rows = []
            while j < len(lines) and lines[j].startswith("|"):
                rows.append(_cells(lines[j]))
                j += 1
            rows = rows[2:]  # no head, no rule
            out.append(Block(i + 1, "usdview-table", "", directive, rows, section))
            directive = ""
            i = j
            continue
        if ln.strip():
            directive = ""
        i += 1
    return out


def _cells(row: str) -> list[str]:
    cells = re.split(r"(?<!\\)\|", row.strip())[1:-1]
    return [c.strip().replace("\\*", "*").replace("\\|", "|") for c in cells]


# -- running the blocks -------------------------------------------------------------------------
class GuideRun:
    """Runs the guide's blocks in *folder*, keeping what the checks afterwards need."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.calls = folder / ".usdview_calls"
        self.env = {
            **os.environ,
            "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""),
            "USDVIEW_CALLS": str(self.calls),
        }
        self.usdview_opened: dict[str, list[str]] = {}  # stage -> plugin folders
        self.ran: list[str] = []
        self.hosts: dict[str, usdview_standin.UsdviewHost] = {}

    @contextmanager
    def in_folder(self):
        """In-process work (the shell, the usdview stand-in) in the guide's folder."""
        cwd = Path.cwd()
        os.chdir(self.folder)
        try:
            yield
        finally:
            os.chdir(cwd)

    def run(self, block: Block) -> None:
        where = f"docs/guide.md:{block.line}"
        if block.directive.startswith("file:"):
            name = block.directive.split(":", 1)[1].strip()
            (self.folder / name).write_text(block.text)
            self.ran.append(f"file {name}")
        elif block.lang == "sh":
            self._sh(block, where)
        elif block.lang == "python":
            self._python(block, where)
        elif block.lang == "text" and block.text.startswith("$ artbody shell "):
            self._shell(block, where)
        elif block.lang == "usdview-table":
            self._usdview(block, where)
        else:
            pytest.fail(f"{where}: a ```{block.lang} block this test neither runs nor writes")

    def _subprocess(self, argv: list[str], where: str) -> str:
        r = subprocess.run(
            argv,
            cwd=self.folder,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, f"{where}: exit {r.returncode}\n{r.stdout}\n{r.stderr}"
        assert "Traceback" not in r.stderr, f"{where}:\n{r.stderr}"
        return r.stdout

    def _sh(self, block: Block, where: str) -> None:
        before = self._calls()
        script = "set -euo pipefail\n" + USDVIEW_STUB + block.text
        out = self._subprocess(["bash", "-c", script], where)
        for m in re.finditer(r"^(\S+): (\d+) error\(s\)$", out, re.M):
            assert m.group(2) == "0", f"{where}: {m.group(0)}"
        for stage, folders in self._calls()[len(before) :]:
            self._open_in_usdview(stage, folders, where)
        self.ran.append("sh")

    def _calls(self) -> list[tuple[str, list[str]]]:
        if not self.calls.exists():
            return []
        rows = [ln.split("\t") for ln in self.calls.read_text().splitlines()]
        return [(stage, [f for f in env.split(os.pathsep) if f]) for stage, env in rows]

    def _open_in_usdview(self, stage: str, folders: list[str], where: str) -> None:
        """usdview started as the block says: the ArtBody menu comes from the folders it put
        on PXR_PLUGINPATH_NAME."""
        # Appended to what PXR_PLUGINPATH_NAME held: ours are the last two.
        ours = folders[-2:]
        assert [Path(f).name for f in ours] == ["usdview", "schema_plugin"], (where, folders)
        assert all((Path(f) / "plugInfo.json").is_file() for f in ours)
        with self.in_folder():
            usdview_standin.install(folders)
            host = usdview_standin.UsdviewHost(self.folder / stage)
            assert "ArtBody >" in host.items(), where
        self.usdview_opened[stage] = folders
        self.hosts[stage] = host

    def _python(self, block: Block, where: str) -> None:
        self._subprocess([sys.executable, "-c", block.text], where)
        self.ran.append("python")

    def _shell(self, block: Block, where: str) -> None:
        from usd_artbody.frontends.shell import Shell

        lines = block.text.splitlines()
        argv = shlex.split(lines[0][2:])
        assert argv[:2] == ["artbody", "shell"] and len(argv) == 3, (where, argv)
        typed, expected = [], []
        for ln in lines[1:]:
            m = PROMPT.match(ln)
            if m:
                typed.append(m.group(2))
                expected.append(("prompt", m.group(1)))
            else:
                expected.append(("line", ln))
        pattern = ""
        for kind, text in expected:
            if kind == "prompt":
                pattern += re.escape(text)
            elif text.endswith("..."):
                pattern += re.escape(text[:-3]) + r"[^\n]*\n"
            else:
                pattern += re.escape(text) + r"\n"
        out, err = io.StringIO(), io.StringIO()
        with self.in_folder():
            shell = Shell(
                argv[2],
                stdin=io.StringIO("\n".join(typed) + "\n"),
                stdout=out,
                stderr=err,
                interactive=True,
            )
            code = shell.run()
        assert code == 0 and err.getvalue() == "", (where, err.getvalue())
        got = out.getvalue()
        assert re.match(pattern, got), f"{where}: the shell printed\n{got}"
        self.ran.append("shell")

    def _usdview(self, block: Block, where: str) -> None:
        from usd_artbody.frontends.usdview import prompt

        stage = block.directive.split(":", 1)[1].strip()
        assert stage in self.hosts, f"{where}: no usdview was started on {stage} before"
        host = self.hosts[stage]
        with self.in_folder():
            try:
                for row in block.rows:
                    self._usdview_row(host, row, where, prompt)
            finally:
                prompt.set_prompt(None)
        self.ran.append("usdview")

    def _usdview_row(self, host, row: list[str], where: str, prompt) -> None:
        _step, select, item, fill, listed = row
        where = f"{where} ({item})"
        names = re.findall(r"`([^`]+)`", select)
        body = Body.find(host.stage) if names else None
        host.select(*(str(body.joint(n).path) for n in names))
        frame = re.search(r"frame (\S+)", select)
        if frame:
            host.set_frame(float(frame.group(1)))
        seen: list = []

        def answer(title, fields):
            seen.append(fields)
            by_label = {f.label: f for f in fields}
            values = {}
            for part in _split_fill(fill):
                m = re.fullmatch(r"(.+?) (?:`([^`]*)`|(on))", part)
                assert m, (where, part)
                assert m.group(1) in by_label, (where, m.group(1), list(by_label))
                values[by_label[m.group(1)].name] = True if m.group(3) else m.group(2)
            return values

        prompt.set_prompt(answer)
        host.trigger("ArtBody", *item.split(" ▸ "))
        status = host.api.status[-1]
        assert not status.startswith("ArtBody: error") and "internal error" not in status, (
            where,
            status,
        )
        if not listed:
            assert not seen or not seen[0], where
            return
        (fields,) = seen
        labels = [f.label for f in fields]
        want = [x.strip() for x in listed.split(",")]
        it = iter(labels)
        for w in want:  # the listed fields, in the dialog's order
            label = w.rstrip("*")
            assert label in it, f"{where}: the dialog's fields are {labels}, not {want}"
            f = fields[labels.index(label)]
            assert f.required == w.endswith("*"), (where, label, f.required)
        # The defaults the guide promises: joints from the selection, time from the frame.
        ids = [f"#{body.joint(n).id}" for n in names] if names else []
        joints = [f for f in fields if f.kind == "joint"]
        for k, f in enumerate(joints[: len(ids)]):
            assert f.default == ids[k], (where, f.name, f.default, ids)
        for f in fields:
            if f.name == "time" and frame:
                assert float(f.default) == float(frame.group(1)), (where, f.default)


def _split_fill(fill: str) -> list[str]:
    """'GEOMETRY `a, b`, key on' -> ['GEOMETRY `a, b`', 'key on'] (commas outside quotes)."""
    parts, cur, quoted = [], "", False
    for ch in fill:
        if ch == "`":
            quoted = not quoted
        if ch == "," and not quoted:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur.strip())
    return parts


# -- the test -----------------------------------------------------------------------------------
def _pieces(stage: Usd.Stage) -> list[Usd.Prim]:
    """Every Mesh of the body, each asserted to sit under a joint (no unbound copy)."""
    body = Body.find(stage)
    out = []
    for prim in Usd.PrimRange(body.prim):
        if prim.IsA(UsdGeom.Gprim):
            parent = prim.GetParent()
            assert has_api(parent, S.JOINT_API), f"{prim.GetPath()} is not under a joint"
            assert has_api(prim, S.SKIN_API), prim.GetPath()
            out.append(prim)
    return out


def _link_end(stage: Usd.Stage, joint: str, time: float) -> np.ndarray:
    body = Body.find(stage)
    rig = Rig.from_body(body, time)
    _, ends = rig.link_points(rig.world_matrices(*read_local(body, rig, time)))
    return ends[rig.index(joint)]


@pytest.mark.slow
def test_the_guide_runs_and_says_true(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="the guide renders: pip install -e .[render]")
    if not ROBOTCOP.is_file():
        pytest.fail("inventor-data is not installed")
    (tmp_path / "examples").symlink_to(REPO / "examples", target_is_directory=True)
    blocks = parse_guide(GUIDE.read_text())
    run = GuideRun(tmp_path)
    for block in blocks:
        run.run(block)
    # Each front end's part of the experiment ran.
    experiment = [b for b in blocks if b.section == "The experiment in four steps"]
    assert {b.lang for b in experiment} >= {"sh", "python", "text", "usdview-table"}
    assert "file experiment.artbody" in run.ran and "file arm.json" in run.ran

    # The experiment, in each of the five front ends.
    results = {}
    for name in ("api", "cli", "script", "shell", "usdview"):
        stage = Usd.Stage.Open(str(tmp_path / f"{name}.usda"))
        results[name] = stage
        assert validate(stage) == [], name
        body = Body.find(stage)
        assert len(body.joints()) == 20
        pieces = _pieces(stage)
        assert len(pieces) == 22, name  # 18 facesets, 4 of them split or shared
        # Calibrated into the mannequin's centimetres: about 1.75 m tall.
        assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
        head = _link_end(stage, "head", 0)
        assert 170 < head[1] < 180, (name, head)
        # The clip: frames 0..72 on the pelvis; the key; the reach, keyed at 84.
        pelvis = body.joint("pelvis").prim.GetAttribute("xformOp:translate")
        assert pelvis.GetTimeSamples() == [float(t) for t in range(73)], name
        knee = body.joint("l_knee")
        assert 84.0 in knee.prim.GetAttribute("xformOp:orient").GetTimeSamples()
        assert knee.dof_values(84) == pytest.approx([0.0], abs=1e-5)
        assert knee.dof_values(72)[0] > 10  # bent by the walk before
        end = _link_end(stage, "l_wrist", 84)
        np.testing.assert_allclose(end, [35, 155, 195], atol=1e-3, err_msg=name)
        assert np.linalg.norm(_link_end(stage, "l_wrist", 72) - end) > 20  # it moved there
        assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 84)
    # Every front end did import, new-body, bind on one stage: the same file, byte for byte,
    # no imported mesh left, every piece tracing back to the mannequin's faces.
    text = (tmp_path / "script.usda").read_text()
    for name in ("api", "cli", "shell", "usdview"):
        assert (tmp_path / f"{name}.usda").read_text() == text, name
    stage = results["script"]
    assert not stage.GetPrimAtPath("/Mannequin/Geom")
    faces: dict[str, list[int]] = {}
    for prim in _pieces(stage):
        assert prim.GetAttribute("artbody:sourceFile").Get() == "demo/mannequin.usda"
        name = prim.GetAttribute("artbody:sourceFaceset").Get()
        faces.setdefault(name, []).extend(prim.GetAttribute("artbody:sourceFaceIndices").Get())
    geo = Usd.Stage.Open(str(tmp_path / "demo" / "mannequin.usda"))
    for mesh in (UsdGeom.Mesh(p) for p in geo.Traverse() if p.IsA(UsdGeom.Mesh)):
        count = len(mesh.GetFaceVertexCountsAttr().Get())
        assert sorted(faces.pop(mesh.GetPrim().GetName())) == list(range(count))
    assert not faces
    # usdview's Save wrote the undo journal: the CLI takes back usdview's last edit.
    r = run_cli("undo", tmp_path / "usdview.usda", "-o", tmp_path / "undone.usda")
    assert r.code == 0 and "undid time-range 0 84" in r.out, r
    # The pictures and the report.
    for picture in ("mannequin.png", "reach.png", "robotcop.png", "robotcop_facesets.png"):
        assert (tmp_path / picture).stat().st_size > 10_000, picture
    assert "== overlapping test ==" in (tmp_path / "report.txt").read_text()

    # Real data: robotcop.iv, bound without calibration, keyed.
    stage = Usd.Stage.Open(str(tmp_path / "robotcop.usda"))
    assert validate(stage) == []
    assert len(_pieces(stage)) == 96  # 90 facesets, 3 of them split
    elbow = Body.find(stage).joint("r_elbow")
    samples = elbow.prim.GetAttribute("xformOp:orient").GetTimeSamples()
    assert {0.0, 12.0, 24.0} <= set(samples) and max(samples) == 24  # cubic spans: baked
    assert elbow.dof_values(12) == pytest.approx([-100.0], abs=1e-4)
    assert UsdGeom.GetStageUpAxis(stage) == "Z"
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.001)
    assert stage.GetDefaultPrim().GetPath() == "/robotcop"  # the file name, as spelt
    assert not stage.GetPrimAtPath("/robotcop/Geom")  # the imported meshes, bound in place
    sources = {p.GetAttribute("artbody:sourceFile").Get() for p in _pieces(stage)}
    assert sources == {str(ROBOTCOP)}

    # "Every stage the tool writes passes with zero errors."
    for path in sorted(tmp_path.glob("*.usda")):
        assert validate(Usd.Stage.Open(str(path))) == [], path.name
    assert set(run.usdview_opened) == {"usdview.usda", "human.usda"}


def test_pictures_are_small_pngs_that_regenerate_sh_makes() -> None:
    """Every picture README.md and docs/ show exists, is a PNG under 300 KB, and is one that
    docs/images/regenerate.sh writes (from the examples' outputs, with artbody render)."""
    script = REPO / "docs" / "images" / "regenerate.sh"
    assert subprocess.run(["bash", "-n", str(script)]).returncode == 0
    made = set(re.findall(r'"\$IMAGES/([\w.-]+\.png)"', script.read_text()))
    shown = set()
    for doc in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for ref in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", doc.read_text()):
            path = (doc.parent / ref).resolve()
            assert path.is_file(), (doc.name, ref)
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", ref
            assert path.stat().st_size < 300_000, (ref, path.stat().st_size)
            shown.add(path.name)
    assert {"legodog_trot.png", "robotcop_animated.png", "cubeman_ik.png"} <= shown
    assert shown <= made, shown - made
