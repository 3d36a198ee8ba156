"""``artbody edit``: the browser editor (extra ``usd-artbody[edit]``: viser).

- :mod:`.server` — the viser server and :func:`main` (``artbody edit STAGE``);
- :mod:`.stage_thread` — one thread applying registry commands in order, each an
  ``artbody run`` line, with the CLI's journal;
- :mod:`.scene` — the stage as scene nodes: meshes once per joint frame, then transforms;
- :mod:`.panels` — the GUI, every edit one registry command;
- :mod:`.picking` — the depth centre of the mesh under a click.
"""

from usd_artbody.frontends.editor.server import EditorServer, main

__all__ = ["EditorServer", "main"]
