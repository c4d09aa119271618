"""Exception types raised by tbgcontrol."""

from __future__ import annotations


class TBGInputError(ValueError):
    """Bad input: a parameter or pose outside its domain, a wrong shape, an unknown option.

    A subclass of :class:`ValueError`, so ``except ValueError`` catches it too. The
    message always names the offending value.
    """
