"""Arm models behind one interface: closed form (the seed's arm) and Pinocchio (URDF)."""

import lazy_loader

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "base": ["Arm", "Terms"],
        "chain": ["EXAMPLE_ARMS", "serial_chain_urdf"],
        "load": ["ArmFile", "load_arm"],
        "two_link": ["TwoLinkArm"],
        "urdf": ["PinocchioArm", "load_urdf"],
    },
)
