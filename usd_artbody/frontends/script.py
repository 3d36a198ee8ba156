"""Edit scripts: one command per line, in the CLI's syntax without the stage and output.

::

    # edits.artbody: run with  artbody run human.usda edits.artbody -o out.usda
    rename #2 spine2
    pose #3 15 0 0 --time 4        # a pose at a time is a key
    set l_knee --limits 0:120
    delete #5
    undo
    redo

The rules:

- words are split as a POSIX shell does (:mod:`shlex`): quote a word with spaces in ``'...'``
  or ``"..."``; a line ending in ``\\`` goes on on the next line;
- ``#`` starts a comment when it begins a word and is not a joint id: ``#5`` is joint 5,
  ``# note`` and ``#note`` are comments; a line whose first word starts with ``#`` is a comment;
- a line is a registry command (``artbody --help`` lists them; ``new-body``, ``import`` and
  ``bind`` work on the script's stage; read-only ones such as ``info``, ``fk``, ``check`` and
  the exports print their result) or ``undo [N]`` / ``redo [N]``; values may come before or
  after options; ``--json`` on a line prints the command's result as JSON (the same JSON as
  ``artbody CMD STAGE --json``);
- relative paths in a script are relative to the current folder, as on the command line.

A script runs as one transaction: the first error (or a result that is not ok: ``check``
finding errors, ``ik`` not reaching without ``--closest``) stops it and the CLI writes nothing;
the error names the line (``edits.artbody:line 3: rename: a joint named 'head' already exists``).

Every command also has one **canonical line** (:func:`format_command`): the command name, the
positional values, then the options that differ from their defaults. ``--record SCRIPT`` on
any editing subcommand appends it, the shell's ``history`` prints it, the journal keeps it.
"""

from __future__ import annotations

import math
import os
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from usd_artbody.commands import registry
from usd_artbody.commands.journal_store import EditSession
from usd_artbody.errors import ArtBodyError, CommandError, InputError

JOURNAL_WORDS = ("undo", "redo")
_JOINT_ID = re.compile(r"#\d+")
_NUMERIC = ("float", "int", "floats", "vec3", "limits")


class ScriptError(CommandError):
    """A script line that cannot be read or run (the message names the line)."""


# -- reading lines ------------------------------------------------------------------------------
def read_script(path: str | os.PathLike[str]) -> str:
    """The text of the script file at *path* (UTF-8); an :class:`InputError` if unreadable."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the script ({exc.strerror})", os.fspath(path)) from None
    return decode_script(data, os.fspath(path))


def decode_script(data: bytes, source: str = "<script>") -> str:
    """A script's bytes as text: UTF-8 (a BOM is dropped), else an :class:`InputError`."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"cannot read the script (not UTF-8 text: byte {exc.start})", source
        ) from None


def strip_comment(text: str, continued: bool = False) -> str:
    """*text* without its comment: from a ``#`` that begins a word and is not a joint id
    (``#N``), or from a ``#`` that begins the line (unless *continued*: the line goes on from
    the one before)."""
    quote: str | None = None
    escaped = False
    for i, ch in enumerate(text):
        if escaped:
            escaped = False
        elif quote == "'":
            quote = None if ch == "'" else quote
        elif ch == "\\":
            escaped = True
        elif quote == '"':
            quote = None if ch == '"' else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or text[i - 1].isspace()):
            first_word = not continued and not text[:i].strip()
            if first_word or not (i + 1 < len(text) and text[i + 1].isdigit()):
                return text[:i]
    return text


_PIECE = re.compile(
    r"""([ \t\r\n]+)|'([^']*)'|"((?:[^"\\]|\\[\s\S])*)"|\\([\s\S])|([^ \t\r\n'"\\]+)|(.)""",
    re.DOTALL,
)
"""One piece of a line: spaces, a '...' word part, a "..." part, an escaped character, plain
characters, or a quote/backslash that starts nothing (unclosed)."""
_IN_DOUBLE = re.compile(r'\\(["\\])')


def shell_words(text: str) -> list[str]:
    """Split *text* into words as ``shlex.split(text, posix=True)`` does, in linear time.

    ``shlex`` grows each word one character at a time (``token += ch``), so a 1 MB word took
    26 s and a 10 MB one never ended; here a word is joined once from its pieces. Raises
    ``ValueError`` (``No closing quotation``, ``No escaped character``) as ``shlex`` does.
    """
    words: list[str] = []
    parts: list[str] = []
    in_word = False
    for m in _PIECE.finditer(text):
        space, single, double, escaped, plain, stray = m.groups()
        if space is not None:
            if in_word:
                words.append("".join(parts))
                parts, in_word = [], False
            continue
        if stray is not None:
            raise ValueError(_stray_error(stray, text, m.start()))
        in_word = True
        if single is not None:
            parts.append(single)
        elif double is not None:
            parts.append(_IN_DOUBLE.sub(r"\1", double))
        else:
            parts.append(escaped if escaped is not None else plain)
    if in_word:
        words.append("".join(parts))
    return words


def _stray_error(stray: str, text: str, at: int) -> str:
    """``shlex``'s words for a quote never closed or a backslash at the end of *text*."""
    if stray == '"':  # inside "...", a backslash at the very end is an unfinished escape
        body = _DOUBLE_BODY.match(text, at + 1)
        if body is not None and body.end() == len(text) - 1 and text.endswith("\\"):
            return "No escaped character"
    return "No escaped character" if stray == "\\" else "No closing quotation"


_DOUBLE_BODY = re.compile(r"(?:[^\"\\]|\\[\s\S])*")


def split_words(text: str) -> list[str]:
    """The words of one line (comment removed, shell quoting); raises ValueError on bad quotes."""
    return shell_words(strip_comment(text))


@dataclass
class ScriptLine:
    """One logical line of a script: where it starts and its words."""

    number: int
    text: str
    words: list[str] = field(default_factory=list)


def read_lines(text: str, source: str = "<script>") -> list[ScriptLine]:
    """The non-empty logical lines of a script (continuations joined, comments removed)."""
    lines: list[ScriptLine] = []
    pending: list[str] = []
    start = 0

    def close(parts: list[str]) -> None:
        logical = " ".join(parts).strip()
        try:
            words = shell_words(logical)
        except ValueError as exc:
            raise ScriptError(f"{source}:line {start}: {exc}") from None
        if words:
            lines.append(ScriptLine(start, logical, words))

    for n, raw in enumerate(text.splitlines(), 1):
        if not pending:
            start = n
        part = strip_comment(raw, continued=bool(pending)).rstrip()
        if (len(part) - len(part.rstrip("\\"))) % 2 == 1:  # an odd number of trailing \
            pending.append(part[:-1])
            continue
        close([*pending, part])
        pending = []
    if pending:
        close(pending)
    return lines


# -- commands as words and back -----------------------------------------------------------------
@dataclass
class ParsedLine:
    """What one line asks for: a registry command with its params, or undo/redo N times."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)
    count: int = 1
    json: bool = False

    @property
    def is_journal(self) -> bool:
        return self.name in JOURNAL_WORDS


def editing_commands() -> list[registry.Command]:
    """The commands a script (and the shell, and the usdview menu) can run."""
    return registry.all_commands()


def parse_words(words: list[str]) -> ParsedLine:
    """Parse one line's words into a command and its params (raises CommandError)."""
    if not words:
        raise CommandError("empty line")
    head, rest = words[0], words[1:]
    if head in JOURNAL_WORDS:
        if len(rest) > 1 or (rest and not rest[0].isdigit()) or (rest and int(rest[0]) < 1):
            raise CommandError(f"{head}: takes an optional step count, got {' '.join(rest)!r}")
        return ParsedLine(head, count=int(rest[0]) if rest else 1)
    try:
        cmd = registry.get(head)
    except CommandError:
        names = ", ".join([c.name for c in editing_commands()] + list(JOURNAL_WORDS))
        raise CommandError(f"unknown command {head!r} (commands: {names})") from None
    as_json = "--json" in rest
    rest = [w for w in rest if w != "--json"]
    return ParsedLine(cmd.name, registry.parse_words(cmd, rest, prog=cmd.name), json=as_json)


def parse_line(text: str) -> ParsedLine | None:
    """Parse one line of text (None for a blank or comment line)."""
    try:
        words = split_words(text)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    return parse_words(words) if words else None


def format_number(x: float | int) -> str:
    """A number as the shortest text that reads back to the same value."""
    if isinstance(x, bool):
        return str(int(x))
    if isinstance(x, int):
        return str(x)
    x = float(x)
    if x == 0 and math.copysign(1.0, x) < 0:
        return "-0.0"
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def quote_word(word: str) -> str:
    """Shell-quote a word, leaving joint ids (``#5``) bare."""
    return word if _JOINT_ID.fullmatch(word) else shlex.quote(word)


def _value_words(p: registry.Param, value: Any) -> list[str]:
    if p.kind in ("float", "int"):
        return [format_number(value)]
    if p.kind in ("floats", "vec3"):
        return [format_number(v) for v in value]
    if p.kind == "limits":
        return [f"{format_number(lo)}:{format_number(hi)}" for lo, hi in value]
    return [quote_word(str(value))]


def _is_default(p: registry.Param, value: Any) -> bool:
    if p.kind == "bool":
        return value is None or bool(value) == bool(p.default)
    if value is None:
        return True
    if p.kind in ("floats", "limits", "strs") and len(value) == 0 and not p.required:
        return True
    if p.default is None:
        return False
    if p.kind in ("float", "int"):
        return float(value) == float(p.default)
    return value == p.default


def format_command(name: str, params: dict[str, Any] | None = None, count: int = 1) -> str:
    """The canonical script line of a command with *params* (or of ``undo``/``redo``)."""
    if name in JOURNAL_WORDS:
        return name if count == 1 else f"{name} {count}"
    cmd = registry.get(name)
    params = params or {}
    words = [cmd.name]
    for p in cmd.params:
        if p.positional and params.get(p.name) is not None:
            words += _value_words(p, params[p.name])
    for p in cmd.params:
        if p.positional or _is_default(p, params.get(p.name)):
            continue
        if p.kind == "bool":  # on by default: --no-FLAG turns it off
            words.append("--no-" + p.flag[2:] if p.default else p.flag)
            continue
        if p.kind == "strs":  # repeatable: the option once per value
            value = params[p.name]
            many = [value] if isinstance(value, str) else value
            words += [f"{p.flag}={quote_word(str(v))}" for v in many]
            continue
        values = _value_words(p, params[p.name])
        if len(values) == 1 and values[0].startswith("-") and p.kind not in _NUMERIC:
            words.append(f"{p.flag}={values[0]}")
        else:
            words += [p.flag, *values]
    return " ".join(words)


# -- running ------------------------------------------------------------------------------------
@dataclass
class LineResult:
    """What running one line did: its canonical text and the command's message."""

    line: str
    message: str
    data: Any = field(default_factory=dict)
    number: int = 0
    changed: bool = True
    ok: bool = True
    json: bool = False


def run_parsed(
    session: EditSession,
    parsed: ParsedLine,
    strict: bool = True,
    confine: registry.PathConfinement | None = None,
) -> LineResult:
    """Run one parsed line on *session*.

    ``strict``: undo/redo with nothing left, and a Result that is not ok, are errors
    (scripts); else only a message (shell). ``changed``: the line edited the stage (read-only
    and export commands do not). ``confine``: where the line's file params may lead (default:
    the stage's folder, or the current folder for a stage not yet on disk); a path outside is a
    :class:`CommandError` before the command runs.
    """
    if not parsed.is_journal:
        if confine is None:
            confine = registry.PathConfinement.of(session.path or os.path.join(os.getcwd(), "_"))
        confine.check(registry.get(parsed.name), parsed.params)
    line = format_command(parsed.name, parsed.params, parsed.count)
    if parsed.is_journal:
        step = session.undo if parsed.name == "undo" else session.redo
        stack = session.journal.undo_stack if parsed.name == "undo" else session.journal.redo_stack
        if len(stack) < parsed.count:
            msg = (
                f"{parsed.name}: only {len(stack)} step(s) to {parsed.name}"
                if stack
                else f"{parsed.name}: nothing to {parsed.name}"
            )
            if strict:
                raise CommandError(msg)
            return LineResult(line, msg, changed=False)
        labels = []
        for _ in range(parsed.count):
            entry = step()
            if entry is not None:
                labels.append(session.line_of(entry))
        verb = "undid" if parsed.name == "undo" else "redid"
        return LineResult(line, f"{verb} {'; '.join(labels)}")
    result = session.run(parsed.name, parsed.params, line)
    if not result.ok and strict:
        raise CommandError(result.message)
    edits = registry.get(parsed.name).edits
    return LineResult(
        line,
        result.message,
        result.to_json(),
        changed=edits and result.ok,
        ok=result.ok,
        json=parsed.json,
    )


def run_script(
    session: EditSession,
    text: str,
    source: str = "<script>",
    *,
    also: tuple[str | os.PathLike[str] | None, ...] = (),
    allow_outside: bool = False,
) -> list[LineResult]:
    """Run a whole script on *session*; the first error raises :class:`ScriptError`.

    The lines' files (``import`` inputs, ``--report`` and export outputs) must lie in the
    stage's folder, the script's (*source*'s) folder or the folder of a file in *also* (the
    command line's ``-o``), unless *allow_outside* (:class:`registry.PathConfinement`).
    """
    confine = registry.PathConfinement.of(session.path, source, *also, allow_outside=allow_outside)
    results = []
    for sl in read_lines(text, source):
        try:
            result = run_parsed(session, parse_words(sl.words), confine=confine)
        except ArtBodyError as exc:
            raise ScriptError(f"{source}:line {sl.number}: {exc}") from exc
        result.number = sl.number
        results.append(result)
    return results


def append_record(path: str, lines: list[str]) -> None:
    """Append *lines* to the script at *path* (``--record``), creating it when missing."""
    if not lines:
        return
    with open(path, "a", encoding="utf-8") as f:
        f.write("".join(line + "\n" for line in lines))
