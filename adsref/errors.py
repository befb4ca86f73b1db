"""Errors the user can act on.  The CLI prints them as one line and exits 2.

Every exception class of adsref survives ``pickle`` (a process pool or a Dask worker sends a point's error
back to the sweep that way): :class:`SceneError` and its subclasses rebuild themselves from their attributes
and ``args`` without calling ``__init__``, so a subclass may take any constructor arguments."""

from __future__ import annotations

__all__ = ["SceneError", "SweepBusyError", "SweepInterrupted"]


def _rebuild(cls, args: tuple, state: dict):
    """An exception of ``cls`` with these ``args`` and attributes, made without its ``__init__``."""
    exc = cls.__new__(cls, *args)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class SceneError(ValueError):
    """A bad scene file or argument: names the file, the key path, what was expected and what was found."""

    def __init__(self, source: str, keypath: str, message: str):
        self.source = source
        self.keypath = keypath
        self.message = message
        where = f"{source}: {keypath}: " if keypath else f"{source}: "
        super().__init__(where + message)

    def __reduce__(self):
        return _rebuild, (type(self), self.args, dict(self.__dict__))


class SweepBusyError(SceneError):
    """Another ``adsref sweep`` holds the results directory (``pid``: its process id, or None if unknown)."""

    def __init__(self, out: str, pid: int | None):
        self.pid = pid
        who = f"pid {pid}" if pid is not None else "a process whose pid was not written yet"
        super().__init__(str(out), "--out", f"another adsref sweep ({who}) is running into this directory; "
                                            "wait for it, or pass --wait to start when it ends")


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGINT) during a sweep into ``out``: ``done`` of its ``total`` points have an ok row there
    (``computed`` of them in this run); a rerun of the same command computes the rest."""

    def __init__(self, out: str, done: int, total: int, computed: int):
        self.out, self.done, self.total, self.computed = out, done, total, computed
        super().__init__(out, done, total, computed)

    def __str__(self) -> str:
        return f"{self.done} of {self.total} points done in {self.out} ({self.computed} computed in this run)"
