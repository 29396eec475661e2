"""Arm models behind one interface: closed form (the seed's arm) and Pinocchio (URDF)."""

from .base import Arm, Terms
from .chain import EXAMPLE_ARMS, serial_chain_urdf
from .load import ArmFile, load_arm
from .two_link import TwoLinkArm
from .urdf import PinocchioArm, load_urdf

__all__ = ["Arm", "ArmFile", "EXAMPLE_ARMS", "Terms", "TwoLinkArm", "PinocchioArm", "load_arm", "load_urdf", "serial_chain_urdf"]
