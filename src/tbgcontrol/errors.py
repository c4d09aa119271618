"""Exception types raised by tbgcontrol."""

from __future__ import annotations


class TBGInputError(ValueError):
    """Bad input: a parameter or pose outside its domain, a wrong shape, an unknown option.

    A subclass of :class:`ValueError`, so ``except ValueError`` catches it too. The
    message always names the offending value.
    """


class TBGWarning(UserWarning):
    """Something works, but not as a user might expect: the message says what and why."""


class SingularPoseWarning(TBGWarning):
    """Law (19) asked at a pose with ``|b1| < b1_floor``: the command is the floor's bound."""


class SteepTimeBaseWarning(TBGWarning):
    """``beta`` so close to 1 that the TBG's peak rate is huge (speeds of ``r0 / tf`` times it)."""
