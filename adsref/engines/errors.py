"""The engines' errors: an engine that cannot run here (:class:`EngineUnavailable`, the reason and what to
install) and one that started but did not render (:class:`EngineError`).  Both survive pickle, as every adsref
error does."""

from __future__ import annotations

__all__ = ["EngineError", "EngineUnavailable"]


def _rebuild(cls, args: tuple, state: dict):
    """An exception of ``cls`` with these ``args`` and attributes, made without its ``__init__`` (pickling)."""
    exc = cls.__new__(cls, *args)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class EngineUnavailable(RuntimeError):
    """Engine ``engine`` cannot run here: ``reason`` says what is missing and how to install it."""

    def __init__(self, engine: str, reason: str):
        self.engine = engine
        self.reason = reason
        super().__init__(f"engine {engine} is not available: {reason}")

    def __reduce__(self):
        return _rebuild, (type(self), self.args, dict(self.__dict__))


class EngineError(RuntimeError):
    """Engine ``engine`` started but did not render: ``message`` is what it said (its page's error, console
    errors, a time-out)."""

    def __init__(self, engine: str, message: str):
        self.engine = engine
        self.message = message
        super().__init__(f"engine {engine} failed: {message}")

    def __reduce__(self):
        return _rebuild, (type(self), self.args, dict(self.__dict__))
