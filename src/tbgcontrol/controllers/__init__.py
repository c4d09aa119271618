"""Feedback laws, all with the :class:`Controller` interface; look them up by name."""

from .base import CONTROLLERS, Controller, make_controller, register
from .canudas import CanudasController
from .tbg import TBGController

__all__ = [
    "CONTROLLERS",
    "CanudasController",
    "Controller",
    "TBGController",
    "make_controller",
    "register",
]
