"""``artbody edit STAGE``: the browser editor's server (viser), local only by default.

::

    artbody edit human.usda                 # serving human.usda at http://127.0.0.1:PORT/
    artbody edit human.usda --port 8080 --no-open
    artbody edit human.usda --host 0.0.0.0  # EXPOSES the editor to the network: anyone who
                                            # reaches the port can edit (and save) the stage

The server binds ``127.0.0.1`` on a free port unless told otherwise, hides viser's Share
button (it opens a public tunnel), and prints ``serving STAGE at http://HOST:PORT/`` as its
first line. Ctrl-C (SIGINT) or SIGTERM stops it cleanly: the stage thread finishes its queue,
the server and the stage lock are released, and **nothing is saved**: edits are written only
by the page's Save (Quit offers it when there are unsaved edits).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import signal
import socket
import sys
import threading
import webbrowser
from pathlib import Path

from usd_artbody.commands.journal_store import EditSession
from usd_artbody.errors import ArtBodyError

EXTRA_HINT = "the browser editor needs viser: pip install 'usd-artbody[edit]'"


def free_port(host: str) -> int:
    """A TCP port free on *host* now (viser moves on to the next one if it is taken since)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class EditorServer:
    """The editor on one stage file: session, stage thread, viser server, scene and panels.

    Use as a context manager or call :meth:`close`; :attr:`url` is where the page is.
    """

    def __init__(
        self,
        stage_path: str | Path,
        host: str = "127.0.0.1",
        port: int | None = None,
        allow_outside: bool = False,
    ) -> None:
        try:
            import viser
        except ImportError:
            raise ArtBodyError(EXTRA_HINT) from None
        from usd_artbody.frontends.editor.panels import Panels
        from usd_artbody.frontends.editor.scene import SceneView
        from usd_artbody.frontends.editor.stage_thread import StageThread

        self.stage_path = Path(stage_path)
        if self.stage_path.exists():
            self.session = EditSession.open(self.stage_path, allow_outside=allow_outside)
        else:  # as the shell: a new stage, written by the first Save
            self.session = EditSession.new(self.stage_path)
        self.host = host
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # viser's banner is not our output
                self.server = viser.ViserServer(
                    host=host, port=port if port is not None else free_port(host), verbose=False
                )
        except BaseException:
            self.session.close()
            raise
        self.port = int(self.server.get_port())
        self.scene = SceneView(self.server)
        self.thread = StageThread(self.session)
        self.panels = Panels(self.server, self.thread, self.scene, self.stage_path.name)
        self.thread.on_change = self.panels.on_change
        self.thread.on_outcome = self.panels.on_outcome
        self.server.on_client_connect(self._client_connected)
        self.thread.call(self._first_show).result(600)
        self.panels._status(f"editing {self.stage_path}")

    def _first_show(self, session: EditSession) -> None:
        self.panels._sync_all(session)
        ext, centre = self.scene.extent, self.scene.centre
        up = self.scene.last.up_axis if self.scene.last is not None else "Y"
        offset = [0.0, 0.4 * ext, 1.6 * ext] if up == "Y" else [1.6 * ext, -0.4 * ext, 0.4 * ext]
        if up == "Z":
            offset = [0.0, -1.6 * ext, 0.4 * ext]
        x, y, z = (float(c) for c in centre)
        self.server.initial_camera.look_at = (x, y, z)
        x, y, z = (float(c + o) for c, o in zip(centre, offset, strict=True))
        self.server.initial_camera.position = (x, y, z)

    def _client_connected(self, client) -> None:
        ext = self.scene.extent
        client.camera.near, client.camera.far = 0.002 * ext, 50 * ext

    @property
    def url(self) -> str:
        host = self.host if self.host not in ("0.0.0.0", "") else "127.0.0.1"
        return f"http://{host}:{self.port}/"

    def wait(self, stop: threading.Event | None = None) -> None:
        """Block until the page's Quit, or *stop* is set (a signal handler sets it)."""
        while not self.panels.quit_requested.is_set():
            if stop is not None and stop.is_set():
                return
            self.panels.quit_requested.wait(0.2)

    def close(self) -> None:
        """Stop the stage thread (after its queue), the server, and release the stage."""
        self.panels._playing.clear()
        self.thread.stop()
        with contextlib.suppress(Exception):
            self.server.stop()
        self.session.close()

    def __enter__(self) -> EditorServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


DESCRIPTION = (
    "edit a stage in the browser: every action is one registry command, undoable, recorded; "
    "Save writes the stage and its undo journal (needs the edit extra: pip install "
    "'usd-artbody[edit]')"
)


def build_parser() -> argparse.ArgumentParser:
    """The ``artbody edit`` arguments."""
    p = argparse.ArgumentParser(prog="artbody edit", description=DESCRIPTION)
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``artbody edit``'s arguments to *p* (the CLI's subparser, or :func:`build_parser`)."""
    p.add_argument("stage", metavar="STAGE", help="the stage file (a new one is made on Save)")
    p.add_argument("--port", type=int, default=None, help="port (default: a free one)")
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1: this machine only); 0.0.0.0 EXPOSES the "
        "editor to every machine that can reach this one, with no password",
    )
    p.add_argument("--no-open", action="store_true", help="do not open a browser")
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="let the stage's sublayers and references point outside its folder",
    )


def main(argv: list[str] | None = None) -> int:
    """``artbody edit STAGE [--port N] [--host H] [--no-open]``; returns the exit status."""
    return run(build_parser().parse_args(argv))


def run(args: argparse.Namespace) -> int:
    """Serve ``args.stage`` until SIGINT/SIGTERM; returns the exit status."""
    stop = threading.Event()

    def _stop(signum, frame) -> None:
        stop.set()

    try:
        editor = EditorServer(args.stage, args.host, args.port, args.allow_outside)
    except ArtBodyError as exc:
        print(f"artbody edit: {exc}", file=sys.stderr)
        return 1
    old = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        print(f"serving {args.stage} at {editor.url}", flush=True)
        if args.host not in ("127.0.0.1", "localhost", "::1"):
            print(f"warning: {args.host} exposes the editor to the network", flush=True)
        if not args.no_open:
            webbrowser.open(editor.url)
        editor.wait(stop)
    finally:
        dirty = editor.thread.dirty
        editor.close()
        for s, h in old.items():
            signal.signal(s, h)
    if dirty:
        print(f"stopped: unsaved edits to {args.stage} were NOT written", flush=True)
    else:
        print("stopped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
