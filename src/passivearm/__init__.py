"""passivearm: control of manipulators with passive joints through dynamic coupling.

The method is Arai & Tachi's: r actuators drive r controlled operational coordinates, the
passive joints follow through the arm's dynamic coupling, and brakes hold them otherwise.
"""

from ._version import __version__ as __version__
from .coordinates import CoordinateSet, coordinate_names, coordinates
from .coupling import (
    SINGULARITY_TOL,
    CoupledMotion,
    CouplingLaw,
    compensating_accelerations,
    coupled_motion,
    coupling_torque,
    dynamic_singularity,
    eq14_torque,
)
from .errors import (
    ConfigurationError,
    CoordinateError,
    DynamicSingularityError,
    ModelError,
    PassiveArmError,
    UnreachableError,
)
from .models import Arm, ArmFile, PinocchioArm, Terms, TwoLinkArm, load_arm, load_urdf, serial_chain_urdf
from .plan import inverse_kinematics
from .progress import progress_bar

__all__ = [
    "Arm",
    "ConfigurationError",
    "CoordinateError",
    "CoordinateSet",
    "CoupledMotion",
    "CouplingLaw",
    "DynamicSingularityError",
    "ModelError",
    "PassiveArmError",
    "PinocchioArm",
    "SINGULARITY_TOL",
    "Terms",
    "TwoLinkArm",
    "UnreachableError",
    "compensating_accelerations",
    "coordinate_names",
    "coordinates",
    "coupled_motion",
    "coupling_torque",
    "dynamic_singularity",
    "eq14_torque",
    "inverse_kinematics",
    "load_arm",
    "ArmFile",
    "load_urdf",
    "progress_bar",
    "serial_chain_urdf",
]
