"""Key paths into a scene's table, in the syntax of the loader's messages: ``objects[0].material.shininess`` is
``("objects", 0, "material", "shininess")``.  Sweeps put axis values at them and fits name their parameters with
them."""

from __future__ import annotations

import copy
import re

from adsref.scene.load import describe_value

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")
_KEY = re.compile(r"[A-Za-z_]\w*(\[\d+\])*(\.[A-Za-z_]\w*(\[\d+\])*)*")


class PathError(Exception):
    """A key path that does not fit the scene's table (the message says where it stops)."""


def parse_key(key: str) -> tuple | None:
    """``objects[0].material.shininess`` -> ``("objects", 0, "material", "shininess")``; None if malformed."""
    if not _KEY.fullmatch(key):
        return None
    return tuple(m.group(1) if m.group(1) else int(m.group(2)) for m in _TOKEN.finditer(key))


def set_key(data: dict, tokens: tuple, value, scene_source: str) -> None:
    """Put ``value`` at the key path in the scene dict, creating missing tables; lists must hold the index."""
    node, path = data, ""
    for tok, nxt in zip(tokens, tokens[1:] + (None,)):
        here = f"{path}[{tok}]" if isinstance(tok, int) else (f"{path}.{tok}" if path else tok)
        if isinstance(tok, int):
            if not isinstance(node, list):
                raise PathError(f"{path} is {describe_value(node)} in {scene_source}, not an array: [{tok}] has "
                                "no meaning")
            if tok >= len(node):
                raise PathError(f"index {tok} out of range: {path} has {len(node)} entries in {scene_source}")
        elif not isinstance(node, dict):
            raise PathError(f"{path} is {describe_value(node)} in {scene_source}, not a table: .{tok} has no "
                            "meaning")
        if nxt is None:
            node[tok] = copy.deepcopy(value)
            return
        if isinstance(tok, str) and tok not in node:
            if isinstance(nxt, int):
                raise PathError(f"{here} is not in {scene_source}: index {nxt} out of range (0 entries)")
            node[tok] = {}
        node, path = node[tok], here
