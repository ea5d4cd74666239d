"""Errors the toolkit raises for bad input; each names the file and what is wrong."""

from __future__ import annotations


class HampError(Exception):
    """Base class of the toolkit's documented errors."""


class InputError(HampError):
    """A recording, manifest or config that cannot be read or mapped.

    Parameters
    ----------
    path
        The file concerned (or ``""`` when there is none).
    reason
        What is wrong, in one line (e.g. ``"line 212: expected 66 values, found 65"``).
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}" if self.path else reason)


class ConfigError(HampError):
    """An invalid configuration file or value; the message lists every problem found."""


class ModelError(HampError):
    """A model file that is invalid, of an unknown major version, or lacks a task."""


class PlanningError(HampError):
    """A motion the planner refuses: unreachable pose, joint-limit or speed violation."""
