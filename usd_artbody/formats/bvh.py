"""Biovision Hierarchy (BVH) motion files: parse and write, pure Python and numpy.

A BVH file has two sections::

    HIERARCHY
    ROOT Hips
    {
        OFFSET 0 0 0
        CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
        JOINT Chest
        {
            OFFSET 0 5.21 0
            CHANNELS 3 Zrotation Xrotation Yrotation
            End Site
            {
                OFFSET 0 3.87 0
            }
        }
    }
    MOTION
    Frames: 2
    Frame Time: 0.033333
    8.03 35.01 88.36 -3.41 14.78 -164.35 13.09 40.30 -24.60
    7.81 35.10 86.47 -3.78 12.94 -166.97 12.64 42.57 -22.34

Conventions, as most readers (bvhio, Blender, fairmotion) take them:

- **rest pose**: every joint's frame is parallel to the file's axes and sits at its OFFSET from
  its parent; all channels zero is the rest pose (plus the root's position channels).
- **position channels** set those components of the joint's translation in its parent's frame,
  *replacing* the OFFSET's (so a root with ``OFFSET 0 0 0`` is where its channels put it, and a
  joint exported with 6 channels carries its bone offset in them); components without a
  channel keep the OFFSET's. This is bvhio's and Blender's reading; files whose root OFFSET is
  zero (the usual case) read the same under the "add to the OFFSET" reading too.
- **rotation channels** are intrinsic rotations in the listed order: ``Zrotation Xrotation
  Yrotation`` is ``R = Rz @ Rx @ Ry`` (column vectors; Y turns first). In this package's
  rotation-order names (:mod:`usd_artbody.kinematics.rotations`, UsdGeom's ``rotateXYZ`` sense:
  the first
  letter turns first) that is order ``"YXZ"``, the channel order reversed:
  :attr:`BvhJoint.rotation_order`. Angles are degrees. A joint listing fewer than three
  rotation channels has the missing axes at zero.

The reader accepts any number (0 to 6) and order of channels per joint, position channels on
any joint, several ROOTs, keywords in any letter case, CRLF line ends and a UTF-8 BOM. It
raises :class:`~usd_artbody.errors.InputError` naming the file, the line and the joint for:
unbalanced braces, unknown keywords, a CHANNELS count that does not match its names, unknown
or repeated channel names, a malformed OFFSET, duplicate joint names, a missing MOTION
section, a bad ``Frames:`` or ``Frame Time:`` line, a frame line with too few or too many
numbers, a non-number (or NaN/inf) in the motion, and fewer or more frame lines than
``Frames:`` says. The motion block is converted with numpy in one call.
"""

from __future__ import annotations

import itertools
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usd_artbody.errors import InputError
from usd_artbody.formats.numbers import MAX_COORDINATE, MAX_DEPTH, plain_float, plain_int
from usd_artbody.formats.opener import read_input
from usd_artbody.kinematics.rotations import euler_to_quat, quat_mul, quat_rotate
from usd_artbody.model.skeleton_spec import SkeletonSpec

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
CHANNEL_NAMES = POSITION_CHANNELS + ROTATION_CHANNELS
_CHANNEL_CANON = {c.lower(): c for c in CHANNEL_NAMES}
_TOKEN = re.compile(r"[{}]|[^\s{}]+")
_FRAMES = re.compile(r"^\s*frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*frame\s+time\s*:\s*(\S*)\s*$", re.IGNORECASE)


@dataclass
class BvhJoint:
    """One joint of a BVH hierarchy.

    Attributes
    ----------
    name
        The joint's name as written (after ``ROOT``/``JOINT``).
    parent
        Index of the parent joint in :attr:`BvhFile.joints`, -1 for a root.
    offset
        ``(3,)`` offset from the parent joint (rest pose, parent's axes).
    channels
        Channel names in file order (``Xposition`` ... ``Zrotation``).
    end_site
        ``(3,)`` offset of the ``End Site`` below the joint, or None.
    line
        Line number (1-based) of the joint's ``ROOT``/``JOINT`` line (0 when made in code).
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]
    end_site: np.ndarray | None = None
    line: int = 0

    @property
    def has_position(self) -> bool:
        """Whether the joint has any position channel."""
        return any(c in POSITION_CHANNELS for c in self.channels)

    @property
    def channel_rotation_order(self) -> str:
        """The rotation axes in channel order, missing axes appended: ``"ZXY"`` for
        ``Zrotation Xrotation Yrotation`` (the outermost rotation first)."""
        order = "".join(c[0] for c in self.channels if c in ROTATION_CHANNELS)
        return order + "".join(a for a in "XYZ" if a not in order)

    @property
    def rotation_order(self) -> str:
        """The package's rotation order (first letter turns first): the channel order
        reversed, ``"YXZ"`` for ``Zrotation Xrotation Yrotation``."""
        return self.channel_rotation_order[::-1]


@dataclass
class BvhFile:
    """A parsed BVH file: the joints (parents before children, in file order, which is also
    the order of the motion's channels) and the motion.

    Attributes
    ----------
    joints
        The joints, depth first as written.
    frame_time
        Seconds per frame (``Frame Time:``).
    motion
        ``(F, C)`` channel values, one row per frame, channels in joint order.
    source
        The file read (for messages).
    """

    joints: list[BvhJoint]
    frame_time: float
    motion: np.ndarray
    source: str = "<bvh>"
    _cache: tuple[tuple[int, int], dict[str, int], dict[int, list[int]]] | None = field(
        default=None, init=False, repr=False, compare=False
    )

    # -- layout --------------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def parents(self) -> np.ndarray:
        return np.array([j.parent for j in self.joints], dtype=np.int64)

    @property
    def frame_count(self) -> int:
        return int(self.motion.shape[0])

    @property
    def channel_count(self) -> int:
        return int(sum(len(j.channels) for j in self.joints))

    @property
    def frame_rate(self) -> float:
        """Frames per second, ``1 / frame_time``."""
        return 1.0 / self.frame_time

    def channel_offsets(self) -> np.ndarray:
        """Start column of each joint's channels in :attr:`motion` (length n + 1)."""
        counts = [len(j.channels) for j in self.joints]
        return np.concatenate([[0], np.cumsum(counts, dtype=np.int64)]).astype(np.int64)

    def index(self, name: str) -> int:
        """Index of the joint called *name* (KeyError when there is none)."""
        return self._layout()[0][name]

    def children(self, i: int) -> list[int]:
        """Indices of joint *i*'s children, in file order."""
        return list(self._layout()[1].get(i, ()))

    def _layout(self) -> tuple[dict[str, int], dict[int, list[int]]]:
        """Name -> index and parent -> children, built once per joint list (a scan of every
        joint per look-up made a 10,000-joint file take minutes)."""
        key = (id(self.joints), len(self.joints))
        if self._cache is None or self._cache[0] != key:
            names: dict[str, int] = {}
            kids: dict[int, list[int]] = {}
            for k, j in enumerate(self.joints):
                names.setdefault(j.name, k)
                kids.setdefault(j.parent, []).append(k)
            self._cache = (key, names, kids)
        return self._cache[1], self._cache[2]

    def channel(self, joint: int | str, name: str) -> np.ndarray:
        """The ``(F,)`` values of one channel of a joint (KeyError when it has none)."""
        i = joint if isinstance(joint, int) else self.index(joint)
        chans = self.joints[i].channels
        if name not in chans:
            raise KeyError(f"{self.joints[i].name} has no {name} channel")
        return self.motion[:, int(self.channel_offsets()[i]) + chans.index(name)]

    # -- poses ---------------------------------------------------------------------------------
    def rest_positions(self) -> np.ndarray:
        """Rest positions ``(n, 3)`` of the joints in the file's space (offsets summed)."""
        pos = np.zeros((len(self.joints), 3))
        for i, j in enumerate(self.joints):
            pos[i] = j.offset + (pos[j.parent] if j.parent >= 0 else 0.0)
        return pos

    def local_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Each frame's local rotations ``(F, n, 4)`` (w, x, y, z) and translations
        ``(F, n, 3)`` of every joint in its parent's frame, by the conventions of the module
        docstring."""
        f, n = self.frame_count, len(self.joints)
        q = np.empty((f, n, 4))
        t = np.empty((f, n, 3))
        off = self.channel_offsets()
        for i, j in enumerate(self.joints):
            cols = self.motion[:, off[i] : off[i + 1]]
            t[:, i] = j.offset
            euler = np.zeros((f, 3))
            for k, c in enumerate(j.channels):
                axis = "XYZ".index(c[0])
                if c in POSITION_CHANNELS:
                    t[:, i, axis] = cols[:, k]
                else:
                    euler[:, axis] = cols[:, k]
            q[:, i] = euler_to_quat(euler, j.rotation_order)
        return q, t

    def world_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Each frame's world rotations ``(F, n, 4)`` and positions ``(F, n, 3)``."""
        lq, lt = self.local_transforms()
        wq = np.empty_like(lq)
        wt = np.empty_like(lt)
        for i, j in enumerate(self.joints):
            p = j.parent
            if p < 0:
                wq[:, i], wt[:, i] = lq[:, i], lt[:, i]
            else:
                wq[:, i] = quat_mul(wq[:, p], lq[:, i])
                wt[:, i] = wt[:, p] + quat_rotate(wq[:, p], lt[:, i])
        return wq, wt


# -- reading -----------------------------------------------------------------------------------
class _Tokens:
    """The hierarchy's tokens with their line numbers, read front to back."""

    def __init__(self, lines: list[str], source: str) -> None:
        self.items: list[tuple[str, int]] = []
        self.lines = lines
        self.source = source
        self.pos = 0
        for no, text in enumerate(lines, 1):
            toks = _TOKEN.findall(text)
            if toks and toks[0].upper() == "MOTION":
                self.items.append(("MOTION", no))
                break
            self.items.extend((t, no) for t in toks)

    def fail(self, msg: str, line: int | None, node: str | None = None) -> InputError:
        return InputError(msg, self.source, f"line {line}" if line else None, node)

    def peek(self) -> tuple[str, int] | None:
        return self.items[self.pos] if self.pos < len(self.items) else None

    def next(self, what: str, node: str | None = None) -> tuple[str, int]:
        if self.pos >= len(self.items):
            last = self.items[-1][1] if self.items else len(self.lines)
            raise self.fail(f"the file ends where {what} was expected", last, node)
        item = self.items[self.pos]
        self.pos += 1
        return item

    def rest_of_line(self, line: int) -> list[str]:
        out = []
        while self.pos < len(self.items) and self.items[self.pos][1] == line:
            tok = self.items[self.pos][0]
            if tok in "{}":
                break
            out.append(tok)
            self.pos += 1
        return out


def _number(tok: str, line: int, toks: _Tokens, node: str, what: str) -> float:
    try:
        v = plain_float(tok)
    except ValueError:
        raise toks.fail(f"{what}: {tok!r} is not a number", line, node) from None
    if not np.isfinite(v):
        raise toks.fail(f"{what}: {tok!r} is not a finite number", line, node)
    if abs(v) > MAX_COORDINATE:
        raise toks.fail(f"{what}: {tok!r} is larger than {MAX_COORDINATE:g}", line, node)
    return v


def _offset(toks: _Tokens, line: int, node: str) -> np.ndarray:
    vals = toks.rest_of_line(line)
    if len(vals) != 3:
        raise toks.fail(f"OFFSET needs 3 numbers, got {len(vals)}", line, node)
    return np.array([_number(v, line, toks, node, "OFFSET") for v in vals])


def _channels(toks: _Tokens, line: int, node: str) -> tuple[str, ...]:
    words = toks.rest_of_line(line)
    if not words:
        raise toks.fail("CHANNELS needs a count and channel names", line, node)
    try:
        count = int(words[0])
    except ValueError:
        raise toks.fail(f"CHANNELS count {words[0]!r} is not an integer", line, node) from None
    names = words[1:]
    if count < 0 or count > 6:
        raise toks.fail(f"CHANNELS count must be 0 to 6, got {count}", line, node)
    if len(names) != count:
        raise toks.fail(f"CHANNELS says {count} but lists {len(names)} name(s)", line, node)
    out = []
    for w in names:
        c = _CHANNEL_CANON.get(w.lower())
        if c is None:
            raise toks.fail(
                f"unknown channel {w!r} (expected {', '.join(CHANNEL_NAMES)})", line, node
            )
        if c in out:
            raise toks.fail(f"channel {c} is listed twice", line, node)
        out.append(c)
    return tuple(out)


def _joint(
    toks: _Tokens,
    joints: list[BvhJoint],
    parent: int,
    kw_line: int,
    names: set[str],
    depth: int = 0,
) -> None:
    """Parse one ROOT/JOINT block (its keyword already read) and its children; *names* are
    the joint names so far (a set: one look-up per joint, not a scan of all before it)."""
    words = toks.rest_of_line(kw_line)
    if not words:
        raise toks.fail("a joint needs a name", kw_line)
    name = " ".join(words)
    if depth > MAX_DEPTH:
        raise toks.fail(f"joints nested more than {MAX_DEPTH} levels deep", kw_line, name)
    if name in names:
        raise toks.fail(f"duplicate joint name {name!r}", kw_line, name)
    names.add(name)
    tok, line = toks.next("'{'", name)
    if tok != "{":
        raise toks.fail(f"expected '{{' after joint {name}, got {tok!r}", line, name)
    open_line = line
    me = len(joints)
    joints.append(BvhJoint(name, parent, np.zeros(3), (), None, kw_line))
    have_offset = have_channels = False
    while True:
        ahead = toks.peek()
        if ahead is None or ahead[0] == "MOTION":
            raise toks.fail(
                f"unbalanced braces: the '{{' of joint {name} is never closed", open_line, name
            )
        tok, line = toks.next("'}'", name)
        kw = tok.upper()
        if tok == "}":
            break
        if kw == "OFFSET":
            if have_offset:
                raise toks.fail("a second OFFSET", line, name)
            joints[me].offset = _offset(toks, line, name)
            have_offset = True
        elif kw == "CHANNELS":
            if have_channels:
                raise toks.fail("a second CHANNELS", line, name)
            joints[me].channels = _channels(toks, line, name)
            have_channels = True
        elif kw == "JOINT":
            if not have_offset:
                raise toks.fail(f"joint {name} has no OFFSET before its children", line, name)
            _joint(toks, joints, me, line, names, depth + 1)
        elif kw == "END":
            site, sline = toks.next("Site", name)
            if site.upper() != "SITE":
                raise toks.fail(f"expected 'End Site', got 'End {site}'", sline, name)
            if joints[me].end_site is not None:
                raise toks.fail("a second End Site", sline, name)
            joints[me].end_site = _end_site(toks, name, sline)
        elif tok == "{":
            raise toks.fail("unbalanced braces: an unexpected '{'", line, name)
        else:
            raise toks.fail(f"unknown keyword {tok!r}", line, name)
    if not have_offset:
        raise toks.fail(f"joint {name} has no OFFSET", kw_line, name)
    if not have_channels:
        raise toks.fail(f"joint {name} has no CHANNELS", kw_line, name)


def _end_site(toks: _Tokens, name: str, line: int) -> np.ndarray:
    node = f"{name} End Site"
    tok, line = toks.next("'{'", node)
    if tok != "{":
        raise toks.fail(f"expected '{{' after End Site, got {tok!r}", line, node)
    open_line = line
    offset = None
    while True:
        ahead = toks.peek()
        if ahead is None or ahead[0] == "MOTION":
            raise toks.fail(
                "unbalanced braces: the '{' of the End Site is never closed", open_line, node
            )
        tok, line = toks.next("'}'", node)
        if tok == "}":
            break
        if tok.upper() == "OFFSET" and offset is None:
            offset = _offset(toks, line, node)
        elif tok.upper() == "OFFSET":
            raise toks.fail("a second OFFSET", line, node)
        else:
            raise toks.fail(f"unknown keyword {tok!r} in an End Site", line, node)
    if offset is None:
        raise toks.fail("End Site has no OFFSET", open_line, node)
    return offset


def parse_bvh(text: str, source: str = "<bvh>") -> BvhFile:
    """Parse BVH text; errors name *source* and the line (see the module docstring)."""
    lines = text.lstrip("\ufeff").splitlines()
    toks = _Tokens(lines, source)
    first = toks.peek()
    if first is None:
        raise InputError("empty file (expected HIERARCHY)", source)
    tok, line = toks.next("HIERARCHY")
    if tok.upper() != "HIERARCHY":
        raise toks.fail(f"expected HIERARCHY, got {tok!r}: not a BVH file", line)
    joints: list[BvhJoint] = []
    names: set[str] = set()
    while True:
        item = toks.peek()
        if item is None:
            last = toks.items[-1][1] if toks.items else 1
            if not joints:
                raise toks.fail("no ROOT joint", last)
            raise toks.fail("missing MOTION section after the hierarchy", last)
        tok, line = toks.next("ROOT or MOTION")
        kw = tok.upper()
        if kw == "MOTION":
            if not joints:
                raise toks.fail("no ROOT joint before MOTION", line)
            break
        if kw == "ROOT":
            _joint(toks, joints, -1, line, names)
        elif tok in "{}":
            raise toks.fail(f"unbalanced braces: an unexpected {tok!r}", line)
        elif kw == "JOINT":
            raise toks.fail("JOINT outside any ROOT (expected ROOT)", line)
        else:
            raise toks.fail(f"unknown keyword {tok!r} (expected ROOT or MOTION)", line)
    motion_line = line
    frame_time, motion = _motion(lines, motion_line, joints, source)
    return BvhFile(joints, frame_time, motion, source)


def _motion(
    lines: list[str], motion_line: int, joints: list[BvhJoint], source: str
) -> tuple[float, np.ndarray]:
    """Parse ``Frames:``, ``Frame Time:`` and the frame lines after the MOTION line."""

    def fail(msg: str, line: int | None) -> InputError:
        return InputError(msg, source, f"line {line}" if line else None)

    if lines[motion_line - 1].split()[1:]:
        raise fail("unexpected text after MOTION", motion_line)
    header: list[tuple[str, int]] = []
    k = motion_line
    while len(header) < 2 and k < len(lines):
        if lines[k].strip():
            header.append((lines[k], k + 1))
        k += 1
    if len(header) < 1:
        raise fail("the file ends where 'Frames:' was expected", motion_line)
    m = _FRAMES.match(header[0][0])
    if not m:
        raise fail(f"expected 'Frames: N', got {header[0][0].strip()!r}", header[0][1])
    try:
        frames = plain_int(m.group(1))
    except ValueError:
        raise fail(
            f"'Frames:' needs a whole number >= 0, got {m.group(1)!r}", header[0][1]
        ) from None
    if frames < 0:
        raise fail(f"'Frames:' needs a whole number >= 0, got {frames}", header[0][1])
    if len(header) < 2:
        raise fail("the file ends where 'Frame Time:' was expected", header[0][1])
    m = _FRAME_TIME.match(header[1][0])
    if not m:
        raise fail(f"expected 'Frame Time: SECONDS', got {header[1][0].strip()!r}", header[1][1])
    try:
        frame_time = plain_float(m.group(1))
    except ValueError:
        frame_time = float("nan")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise fail(f"'Frame Time:' needs a number > 0, got {m.group(1)!r}", header[1][1])
    first = header[1][1]  # 0-based index of the first line after 'Frame Time:'
    rows = [s.split() for s in lines[first:]]
    counts = np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))
    filled = np.nonzero(counts)[0]
    n_chan = sum(len(j.channels) for j in joints)
    if n_chan == 0:  # no channels at all: frame lines are empty
        return frame_time, np.zeros((frames, 0))

    def line_of(frame: int) -> int:
        return first + int(filled[frame]) + 1

    wrong = np.nonzero(counts[filled] != n_chan)[0]
    if wrong.size and wrong[0] < frames:
        f = int(wrong[0])
        got = int(counts[filled[f]])
        raise fail(
            f"frame {f} has {got} number(s), expected {n_chan} "
            f"({'too few' if got < n_chan else 'too many'})",
            line_of(f),
        )
    if len(filled) < frames:
        last = line_of(len(filled) - 1) if len(filled) else first
        raise fail(f"'Frames: {frames}' but only {len(filled)} frame line(s)", last)
    if len(filled) > frames:
        raise fail(
            f"'Frames: {frames}' but there are {len(filled)} frame lines (extra line)",
            line_of(frames),
        )
    tokens = list(itertools.chain.from_iterable(rows[i] for i in filled))
    odd = next((i for i, t in enumerate(tokens) if "_" in t or not t.isascii()), None)
    try:
        if odd is not None:
            raise ValueError(tokens[odd])
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        for idx, tok in enumerate(tokens):
            try:
                plain_float(tok)
            except ValueError:
                raise fail(
                    f"frame {idx // n_chan}: {tok!r} is not a number", line_of(idx // n_chan)
                ) from None
        raise
    bad = np.nonzero(~(np.abs(values) <= MAX_COORDINATE))[0]
    if bad.size:
        idx = int(bad[0])
        what = "not a finite number" if not np.isfinite(values[idx]) else "too large"
        raise fail(
            f"frame {idx // n_chan}: {tokens[idx]!r} is {what} (at most {MAX_COORDINATE:g})",
            line_of(idx // n_chan),
        )
    return frame_time, values.reshape(frames, n_chan)


def load_bvh(path: str | os.PathLike[str]) -> BvhFile:
    """Read a BVH file (see the module docstring for conventions and errors)."""
    p = Path(path)
    data = read_input(p)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    if "\x00" in text:
        raise InputError("not a text file (it holds NUL bytes)", str(p))
    return parse_bvh(text, str(p))


# -- writing -----------------------------------------------------------------------------------
def _fmt(v: float, precision: int) -> str:
    """A number with at most *precision* decimals, trailing zeros dropped (``-0`` as ``0``)."""
    s = f"{float(v) + 0.0:.{precision}f}"
    if float(s) == 0:
        return "0"
    return s.rstrip("0").rstrip(".") if "." in s else s


def dumps_bvh(bvh: BvhFile, precision: int = 6) -> str:
    """BVH text of *bvh*: tab-indented hierarchy, then one line per frame.

    Joints are written depth first from each root; the motion's columns are reordered to
    match when :attr:`BvhFile.joints` is not already in that order. Offsets drop trailing
    zeros; motion values are written with *precision* decimals.
    """
    n = len(bvh.joints)
    kids: list[list[int]] = [[] for _ in range(n)]
    roots: list[int] = []
    for i, j in enumerate(bvh.joints):
        (kids[j.parent] if j.parent >= 0 else roots).append(i)
    out: list[str] = ["HIERARCHY"]
    emitted: list[int] = []

    def emit(i: int, depth: int) -> None:
        j = bvh.joints[i]
        pad = "\t" * depth
        out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(pad + "{")
        out.append(f"{pad}\tOFFSET {' '.join(_fmt(v, precision) for v in j.offset)}")
        out.append(f"{pad}\tCHANNELS {len(j.channels)}" + "".join(f" {c}" for c in j.channels))
        emitted.append(i)
        for k in kids[i]:
            emit(k, depth + 1)
        if j.end_site is not None:
            out.append(f"{pad}\tEnd Site")
            out.append(pad + "\t{")
            out.append(f"{pad}\t\tOFFSET {' '.join(_fmt(v, precision) for v in j.end_site)}")
            out.append(pad + "\t}")
        out.append(pad + "}")

    for r in roots:
        emit(r, 0)
    off = bvh.channel_offsets()
    cols = np.concatenate([np.arange(off[i], off[i + 1]) for i in emitted]).astype(np.int64)
    motion = np.asarray(bvh.motion, dtype=np.float64)[:, cols] + 0.0
    motion[np.abs(motion) < 0.5 * 10.0**-precision] = 0.0
    out.append("MOTION")
    out.append(f"Frames: {motion.shape[0]}")
    out.append(f"Frame Time: {bvh.frame_time:.10g}")
    if motion.shape[1]:
        row = " ".join([f"%.{precision}f"] * motion.shape[1])
        out.extend(row % tuple(r) for r in motion.tolist())
    else:
        out.extend("" for _ in range(motion.shape[0]))
    return "\n".join(out) + "\n"


def write_bvh(bvh: BvhFile, path: str | os.PathLike[str], precision: int = 6) -> Path:
    """Write *bvh* to *path* (atomically: a failed write leaves no file); returns the path."""
    from usd_artbody.stage.authoring import atomic_output

    with atomic_output(path) as tmp:
        tmp.write_text(dumps_bvh(bvh, precision), encoding="utf-8")
    return Path(path)


__all__ = [
    "CHANNEL_NAMES",
    "POSITION_CHANNELS",
    "ROTATION_CHANNELS",
    "BvhFile",
    "BvhJoint",
    "dumps_bvh",
    "load_bvh",
    "parse_bvh",
    "write_bvh",
]


def read_skeleton(path: str | os.PathLike[str], *, allow_outside: bool = False) -> SkeletonSpec:
    """The table's skeleton reader: the hierarchy of a BVH file, the body named after it."""
    from usd_artbody.animation.bvh_motion import body_name_for, bvh_skeleton_spec

    return bvh_skeleton_spec(load_bvh(path), body_name_for(path))


def read_motion(path: str | os.PathLike[str], *, allow_outside: bool = False) -> BvhFile:
    """The table's motion reader: :func:`load_bvh` (hierarchy and frames)."""
    return load_bvh(path)
