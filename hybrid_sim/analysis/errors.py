"""Errors of the analysis package."""

from __future__ import annotations

__all__ = ["AnalysisError"]


class AnalysisError(Exception):
    """A bag cannot be read or analysed; the message (one line) names the file and what is wrong."""
