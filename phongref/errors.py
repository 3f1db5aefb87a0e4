"""Errors that phongref reports to users without a traceback."""

from __future__ import annotations

__all__ = ["PhongrefError", "SceneError", "RenderError"]


class PhongrefError(Exception):
    """Base class of errors whose message is meant for the user as it stands."""


class SceneError(PhongrefError, ValueError):
    """A scene file (or scene mapping) is malformed.

    The message always names the source, the key path and the problem, e.g.
    ``scenes/a.toml: materials.red.kd: must be >= 0, got -0.1``.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: {key}: {problem}")


class RenderError(PhongrefError, RuntimeError):
    """A renderer could not produce an image (e.g. Mitsuba is unusable)."""


class SceneWarning(UserWarning):
    """A scene that loads but holds something that will not show (e.g. kr with the local integrator)."""
