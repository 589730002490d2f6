"""Errors of the bag package. Every message names the file, the offset or the topic involved."""

from __future__ import annotations


class BagError(Exception):
    """Base class of every error raised by :mod:`hybrid_sim.bag`."""


class BagWriteError(BagError):
    """A bag could not be created or written (e.g. the folder already exists)."""


class DiskFullError(BagWriteError):
    """The file system refused a write (ENOSPC/EDQUOT); what was written before stays readable."""


class BagReadError(BagError):
    """A bag folder or MCAP file could not be read (missing, not MCAP, corrupt at an offset)."""


class BagPathError(BagReadError):
    """A file path taken from a bag (metadata.yaml) is not contained in the bag folder, or is listed twice."""


class BagRepairError(BagError):
    """A truncated MCAP file could not be repaired."""


class DefinitionNotFoundError(BagError):
    """No message definition (.msg file or shipped msg_defs entry) exists for a type."""


class UnknownTopicError(BagWriteError):
    """A message was written to a topic that has not been added and has no known type."""


class MessageEncodeError(BagWriteError):
    """A message is not CDR of its topic's type (shorter than the header), or its type has no rclpy class."""
