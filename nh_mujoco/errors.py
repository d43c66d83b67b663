"""Typed errors of nh_mujoco.

Every error a user can cause is a subclass of :class:`NhMujocoError`, itself a
``ValueError``, so callers can catch either.  Messages name the bad value and
what is allowed; the CLI prints the message on one line and exits with code 2.
"""

from __future__ import annotations

from typing import Iterable


class NhMujocoError(ValueError):
    """Base class of all user-facing errors of nh_mujoco."""


class UnknownNameError(NhMujocoError):
    """An unknown vehicle, controller, parameter or option name."""


class BadShapeError(NhMujocoError):
    """An array or list of the wrong length or shape."""


class NonFiniteError(NhMujocoError):
    """A NaN or infinite value where a finite number is required."""


class SingularStateError(NhMujocoError):
    """A state inside the singular set of a map the controller uses."""


class BadParameterError(NhMujocoError):
    """A parameter value outside its allowed range (e.g. dt <= 0)."""


class OutputError(NhMujocoError):
    """An output location that cannot be written."""


class UserLawError(NhMujocoError):
    """A law brought from outside the package that breaks the controller contract or fails while it
    runs (wrong output shape, non-finite output, an exception in its code)."""


def unknown_name(kind: str, name: str, allowed: Iterable[str]) -> UnknownNameError:
    allowed = sorted(allowed)
    return UnknownNameError(
        f"unknown {kind} {name!r}; allowed: {', '.join(allowed) if allowed else '(none)'}")
