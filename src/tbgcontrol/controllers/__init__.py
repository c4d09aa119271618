"""Feedback laws, all with the :class:`Controller` interface; look them up by name."""

from .aicardi import AicardiController
from .base import CONTROLLERS, Controller, make_controller, register
from .canudas import CanudasController
from .polar import PolarController
from .samson import SamsonController
from .tbg import TBGController

__all__ = [
    "CONTROLLERS",
    "AicardiController",
    "CanudasController",
    "Controller",
    "PolarController",
    "SamsonController",
    "TBGController",
    "make_controller",
    "register",
]
