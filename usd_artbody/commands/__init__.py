"""The command set: one registry (:mod:`.registry`), an :class:`Editor` that runs commands with
multi-level undo (:mod:`.journal`), and the commands themselves (:mod:`.body_commands`)."""

from usd_artbody.commands.editor import Editor
from usd_artbody.commands.registry import Command, Param, Result, all_commands, get

__all__ = ["Command", "Editor", "Param", "Result", "all_commands", "get"]
