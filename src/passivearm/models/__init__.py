"""Arm models behind one interface: closed form (the seed's arm) and Pinocchio (URDF)."""

from .base import Arm, Terms
from .two_link import TwoLinkArm
from .urdf import PinocchioArm, load_urdf

__all__ = ["Arm", "Terms", "TwoLinkArm", "PinocchioArm", "load_urdf"]
