"""What the fuzzers share (CI's hypothesis tests and ``benchmarks/fuzz.py``): the memory a run
takes, its bound, and edit scripts as fuzzing inputs (seeds, mutations, a fresh stage each).

Memory is ``tracemalloc``'s peak over one input: Python objects and numpy arrays (numpy
reports its buffers to tracemalloc), not what USD's C++ allocates. The readers fuzzed
(Inventor, BVH, glTF, skeleton JSON) hold their data in exactly those; scripts edit a USD stage,
whose own layers are outside the count.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
import tracemalloc
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
SCRIPTS = DATA / "scripts"

MEMORY_CONSTANT = 32 * 2**20
"""Bytes any input may take whatever its size (imports, caches, a stage's Python views)."""
MEMORY_PER_BYTE = 256
"""Bytes of peak memory allowed per byte of input, on top of :data:`MEMORY_CONSTANT`."""


def memory_bound(size: int) -> int:
    """The peak memory (bytes) an input of *size* bytes may take."""
    return MEMORY_CONSTANT + MEMORY_PER_BYTE * size


@dataclass
class Measured:
    """One run: what it returned or raised, how long it took, its peak memory."""

    result: Any
    error: BaseException | None
    seconds: float
    peak: int


WATCHDOG_SECONDS = 20.0
"""An input still running after this long is stopped as a hang (the per-input time bounds the
fuzzers assert are far lower: this is what makes a real hang fail instead of stalling CI)."""


class Hang(Exception):
    """Raised inside the code under test by the watchdog: the input did not finish."""


def _watchdog(seconds: float):
    """Arm SIGALRM to raise :class:`Hang` after *seconds* (main thread only); returns the
    disarm function."""
    if threading.current_thread() is not threading.main_thread() or seconds <= 0:
        return lambda: None

    def fire(signum, frame):
        raise Hang(f"no result after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)

    def disarm() -> None:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)

    return disarm


def measure(fn: Callable[..., Any], *args: Any, watchdog: float = WATCHDOG_SECONDS) -> Measured:
    """Run ``fn(*args)`` under tracemalloc and a watchdog; exceptions (a :class:`Hang`
    included) are caught and returned."""
    started = not tracemalloc.is_tracing()
    if started:
        tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    t0 = time.perf_counter()
    result = error = None
    disarm = _watchdog(watchdog)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = fn(*args)
    except Exception as exc:  # returned to the caller, who decides what may escape
        error = exc
    finally:
        disarm()
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] - base
    if started:
        tracemalloc.stop()
    return Measured(result, error, seconds, max(peak, 0))


# -- edit scripts ---------------------------------------------------------------------------------
def script_seeds() -> dict[str, str]:
    """Real scripts: ``tests/data/scripts/*.artbody`` and the guide's ``edits.artbody``."""
    seeds = {p.name: p.read_text(encoding="utf-8") for p in sorted(SCRIPTS.glob("*.artbody"))}
    guide = (REPO / "docs" / "guide.md").read_text(encoding="utf-8")
    seeds["guide.md"] = guide.split("```text\n# edits.artbody\n", 1)[1].split("```", 1)[0]
    return seeds


def script_workspace(folder: Path) -> Path:
    """Copy the files the seed scripts name into *folder*/in/ (scripts run in *folder*, so
    whatever a mutated script writes lands there)."""
    inp = folder / "in"
    inp.mkdir(parents=True, exist_ok=True)
    for src in (
        DATA / "meshes" / "groups.obj",
        DATA / "meshes" / "groups.mtl",
        DATA / "meshes" / "tetra.off",
        REPO / "examples" / "bvh" / "clip.bvh",
        REPO / "examples" / "bvh" / "names.json",
    ):
        shutil.copy(src, inp / src.name)
    shutil.copytree(DATA / "usd_sandbox" / "input", inp / "usd", dirs_exist_ok=True)
    shutil.copy(DATA / "usd_sandbox" / "outside.usda", inp / "outside.usda")
    return folder


class ScriptRunner:
    """Runs script bytes as ``artbody run`` does (UTF-8, one transaction) on a fresh copy of
    a human20 stage; the edited root layer is serialised, as saving would."""

    def __init__(self) -> None:
        from usd_artbody.commands.journal_store import EditSession

        session = EditSession.new(journal=False)
        session.run("new-body", {"template": "human20"})
        self.base = session.stage.GetRootLayer()
        self.stage_size = len(self.base.ExportToString())

    def __call__(self, data: bytes, source: str = "fuzz.artbody") -> int:
        from pxr import Sdf, Usd

        from usd_artbody.commands.journal_store import EditSession
        from usd_artbody.frontends.script import decode_script, run_script

        text = decode_script(data, source)
        layer = Sdf.Layer.CreateAnonymous(".usda")
        layer.TransferContent(self.base)
        session = EditSession(Usd.Stage.Open(layer), None, journal=False)
        results = run_script(session, text, source)
        layer.ExportToString()
        return len(results)


NASTY_WORDS = [
    # numbers
    "nan", "-nan", "inf", "-inf", "1e308", "-1e308", "1e400", "1e-320", "0", "-0", "-1",
    "2147483648", "99999999999999999999", "0x10", "1_000", "½",
    # joints and paths
    "#0", "#1", "#-1", "#99999999", "/", "/Human", "/Human/pelvis", "pelvis", "..", "''",
    '""', "in/clip.bvh", "in/usd/reference_up.usda", "../outside.usda",
    # options
    "--time", "--limits", "--at", "--parent", "--type", "--axis", "--scale", "--fps",
    "--start", "--target", "--effector", "--root", "--no-limits", "--strict", "--key",
    "--allow-outside", "--", "-", "--=",
    # syntax
    "'", '"', "\\", "#", "\\\n", ";", "|", "$(x)", "`x`", "*", ":", "0:", "-10:nan",
    "inf:-inf", "1:0", "\x00", "\t", "\r",
    # commands
    "undo", "redo", "undo 1000000", "delete", "reparent", "ik", "key", "unkey", "new-body",
    "set-root", "time-range", "import", "bind", "motion", "rename", "add-joint", "set", "pose",
]  # fmt: skip
NASTY_LINES = [
    "undo 1000000",
    "redo 99",
    "delete #1",
    "reparent #1 #20",
    "reparent #20 #1",
    "time-range 0 1e12 --fps 1e9",
    "time-range 1e308 -1e308",
    "key #3 1e308 0 0 --time 1e308",
    "pose #1 nan nan nan 1 2 3",
    "set-root --scale 0",
    "set-root --scale 1e308 -1e308 0",
    "ik --effector l_wrist --target nan 0 0",
    "ik --effector r_ankle --target 1e308 1e308 1e308 --method ccd --key --time 3",
    "add-joint --parent #1 --name n --at inf 0 0 --link-length -1",
    "set #7 --limits 90:-90",
    "motion in/clip.bvh --start 1e308 --scale nan",
    "new-body --template quadruped",
    "import in/usd/reference_up.usda",
    "bind in/tetra.off --thickness 1e-300",
]


def mutate_script(
    text: str, pick: Callable[[Sequence[Any]], Any], integer: Callable[[int, int], int]
) -> bytes:
    """Mutate a script 1-4 times: bytes flipped, cut, duplicated, deleted or inserted; words
    replaced by nasty ones; lines duplicated, swapped or added. *pick* chooses from a
    sequence and *integer(a, b)* draws from a..b, so hypothesis and ``random`` both drive it."""
    data = bytearray(text.encode("utf-8"))
    for _ in range(integer(1, 4)):
        op = pick(["flip", "cut", "dup", "delete", "insert", "word", "line", "swap", "nasty"])
        if not data and op not in ("insert", "nasty"):
            continue
        n = len(data)
        i = integer(0, max(n - 1, 0))
        j = min(n, i + integer(1, 64))
        if op == "flip":
            data[i] ^= integer(1, 255)
        elif op == "cut":
            del data[i:]
        elif op == "dup":
            data[i:i] = data[i:j]
        elif op == "delete":
            del data[i:j]
        elif op == "insert":
            data[i:i] = bytes(integer(0, 255) for _ in range(integer(1, 8)))
        elif op == "word":
            words = data.split(b" ")
            k = integer(0, len(words) - 1)
            words[k] = pick(NASTY_WORDS).encode("utf-8")
            data = bytearray(b" ".join(words))
        else:
            lines = data.split(b"\n")
            k, m = integer(0, len(lines) - 1), integer(0, len(lines) - 1)
            if op == "line":
                lines.insert(k, lines[m])
            elif op == "swap":
                lines[k], lines[m] = lines[m], lines[k]
            else:
                lines.insert(k, pick(NASTY_LINES).encode("utf-8"))
            data = bytearray(b"\n".join(lines))
    return bytes(data)


# -- through the real CLI, one child process per input -------------------------------------------
CLI_CHILD = "import sys\nfrom usd_artbody.frontends.cli import main\nsys.exit(main(sys.argv[1:]))\n"
"""What each child runs: the console script's own entry point, ``cli.main(argv)``."""

CLI_SECONDS = 30.0
"""Wall-clock limit of one child (startup included: ~1 s for the imports on an idle core);
a child still running then is killed and reported as a hang."""


def mutate_bytes(data: bytes, rng: random.Random) -> bytes:
    """One mutation of a file: a byte flipped, the rest cut, a run duplicated, a number
    inserted or random bytes inserted."""
    if not data:
        return data
    i = rng.randrange(len(data))
    kind = rng.choice(["flip", "cut", "dup", "insert", "digits"])
    if kind == "flip":
        return data[:i] + bytes([data[i] ^ rng.randrange(1, 256)]) + data[i + 1 :]
    if kind == "cut":
        return data[:i]
    if kind == "dup":
        j = min(len(data), i + rng.randrange(1, 256))
        return data[:j] + data[i:j] + data[j:]
    if kind == "digits":
        return data[:i] + str(rng.choice([-1, 0, 2**31, 10**9, 1e308])).encode() + data[i:]
    return data[:i] + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 9))) + data[i:]


@dataclass(frozen=True)
class CliSeed:
    """A real input and the command that reads it: ``import`` (geometry), ``new`` (``--from``,
    a skeleton) or ``run`` (an edit script on a human20 stage)."""

    command: str
    name: str
    data: bytes
    companions: tuple[tuple[str, bytes], ...] = ()
    """Files written beside the input, ``{stem}`` in a name being the input's stem (a
    MakeHuman skeleton reads its base mesh, ``<stem>.obj``, from beside it)."""


def cli_seeds() -> list[CliSeed]:
    """One or more real files for every reader of the format table, and the edit scripts."""
    geometry = [
        *sorted((DATA / "meshes").glob("*.obj")),
        *sorted((DATA / "meshes").glob("*.stl")),
        *sorted((DATA / "meshes").glob("*.ply")),
        *sorted((DATA / "meshes").glob("*.off")),
        DATA / "inventor" / "kits.iv",
        DATA / "inventor" / "kits.bin.iv",
        DATA / "gltf" / "SimpleSkin.gltf",
        DATA / "gltf" / "RiggedSimple.glb",
        DATA / "usd_sandbox" / "input" / "inside.usda",
    ]
    skeletons = [
        *sorted((DATA / "bvh").glob("*.bvh")),
        REPO / "usd_artbody" / "templates" / "human20.json",
    ]
    seeds = [CliSeed("import", p.name, p.read_bytes()) for p in geometry]
    seeds += [CliSeed("new", p.name, p.read_bytes()) for p in skeletons]
    mh = DATA / "makehuman"
    seeds.append(
        CliSeed(
            "new",
            "default.mhskel",
            (mh / "default.mhskel").read_bytes(),
            (("{stem}.obj", (mh / "makehuman_body.obj").read_bytes()),),
        )
    )
    seeds += [CliSeed("run", k, v.encode("utf-8")) for k, v in script_seeds().items()]
    return seeds


@dataclass
class CliOutcome:
    """One child: its exit status (None: killed at the limit), time, stderr, and the files
    it left beside its input (the output included)."""

    label: str
    code: int | None
    seconds: float
    stderr: str
    left: list[str]

    def problem(self) -> str | None:
        """What is wrong with this outcome, None when it is a clean success or a clean error:
        exit 0 or 1, no traceback, no hang, and nothing written when it failed."""
        if self.code is None:
            return f"hang (killed after {self.seconds:.0f} s)"
        if self.code not in (0, 1):
            return f"exit {self.code}: {self.stderr[-400:]}"
        if "Traceback (most recent call last)" in self.stderr:
            return f"traceback: {self.stderr[-400:]}"
        if self.code == 1 and self.left:
            return f"failed but left {self.left}"
        return None


def human_stage(folder: Path) -> Path:
    """A human20 body stage in *folder* (the stage the fuzzed scripts edit)."""
    from usd_artbody.commands.journal_store import EditSession

    session = EditSession.new(journal=False)
    session.run("new-body", {"template": "human20"})
    path = folder / "stage.usda"
    session.stage.GetRootLayer().Export(str(path))
    return path


def run_cli_input(
    seed: CliSeed, data: bytes, folder: Path, stage: Path, seconds: float = CLI_SECONDS
) -> CliOutcome:
    """Run *data* (mutated from *seed*) through ``cli.main`` in a child, in *folder* (empty
    but for the script workspace), killed after *seconds*."""
    folder.mkdir(parents=True, exist_ok=True)
    suffix = ".artbody" if seed.command == "run" else Path(seed.name).suffix
    src = folder / f"input{suffix}"
    src.write_bytes(data)
    for name, blob in seed.companions:
        (folder / name.replace("{stem}", src.stem)).write_bytes(blob)
    out = folder / "out.usda"
    if seed.command == "import":
        argv = ["import", str(src), "-o", str(out)]
    elif seed.command == "new":
        argv = ["new", "--from", str(src), str(out)]
    else:
        shutil.copy(stage, folder / "stage.usda")
        argv = ["run", str(folder / "stage.usda"), str(src), "-o", str(out)]
    before = set(os.listdir(folder))
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            [sys.executable, "-c", CLI_CHILD, *argv],
            cwd=folder,
            env=env,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            timeout=seconds,
        )
        code: int | None = proc.returncode
        stderr = proc.stderr.decode("utf-8", "replace")
    except subprocess.TimeoutExpired as exc:  # subprocess.run has killed it
        code, stderr = None, (exc.stderr or b"").decode("utf-8", "replace")
    left = sorted(set(os.listdir(folder)) - before)
    return CliOutcome(f"{seed.command} {seed.name}", code, time.perf_counter() - t0, stderr, left)


def fuzz_cli(
    count: int,
    seed: int = 0,
    workers: int = 2,
    seconds: float = CLI_SECONDS,
    in_turn: bool = True,
) -> list[CliOutcome]:
    """*count* mutated inputs (of the seeds in turn, then at random; all at random without
    *in_turn*), *workers* children at a time."""
    import tempfile
    from concurrent.futures import ThreadPoolExecutor

    rng = random.Random(seed)
    seeds = cli_seeds()
    jobs = []
    for k in range(count):
        s = seeds[k] if in_turn and k < len(seeds) else rng.choice(seeds)
        if s.command == "run":
            data = mutate_script(s.data.decode("utf-8"), rng.choice, rng.randint)
        else:
            data = mutate_bytes(s.data, rng)
        jobs.append((k, s, data))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        stage = human_stage(root)

        def one(job: tuple[int, CliSeed, bytes]) -> CliOutcome:
            k, s, data = job
            folder = root / f"i{k}"
            if s.command == "run":  # the scripts name in/..., beside them
                script_workspace(folder)
            return run_cli_input(s, data, folder, stage, seconds)

        with ThreadPoolExecutor(workers) as pool:
            return list(pool.map(one, jobs))
