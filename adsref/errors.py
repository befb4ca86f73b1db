"""Errors the user can act on.  The CLI prints them as one line and exits 2."""

from __future__ import annotations


class SceneError(ValueError):
    """A bad scene file or argument: names the file, the key path, what was expected and what was found."""

    def __init__(self, source: str, keypath: str, message: str):
        self.source = source
        self.keypath = keypath
        self.message = message
        where = f"{source}: {keypath}: " if keypath else f"{source}: "
        super().__init__(where + message)
