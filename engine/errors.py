"""Domain exceptions of the engine: each message names the field, the value and the limit."""

from __future__ import annotations


class IxiError(ValueError):
    """Base class of every error the engine raises on bad input."""


class GeometryError(IxiError):
    """A robot profile is missing a field, or a value breaks its limit."""


class KinematicsError(IxiError):
    """Poses or wheel angles handed to the kinematics are malformed or out of range."""


class IdentificationError(IxiError):
    """An identification experiment's design or data is malformed or past a limit."""
