"""The one exception type of the evaluation: a problem with the data or the configuration."""

from __future__ import annotations


class EvaluationError(ValueError):
    """Evaluation cannot give a trustworthy answer; the message says why and what to change."""


class DegenerateGeometryError(EvaluationError):
    """The points do not determine a transform (collinear joints, no spread)."""


class DegenerateSignalError(EvaluationError):
    """The signals do not determine a time offset (no motion, no overlap, flat correlation)."""
