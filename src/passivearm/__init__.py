"""passivearm: control of manipulators with passive joints through dynamic coupling.

The method is Arai & Tachi's: r actuators drive r controlled operational coordinates, the
passive joints follow through the arm's dynamic coupling, and brakes hold them otherwise.
"""

import lazy_loader

from ._version import __version__ as __version__

#: The subpackages and modules a user reaches as attributes (``pa.sim.simulate``), loaded on first use.
SUBPACKAGES = ("analysis", "control", "experiments", "models", "plan", "report", "safety", "sim", "supervisor", "viz")

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submodules=SUBPACKAGES,
    submod_attrs={
        "coordinates": ["CoordinateSet", "coordinate_names", "coordinates"],
        "coupling": [
            "SINGULARITY_TOL", "CoupledMotion", "CouplingLaw", "compensating_accelerations", "coupled_motion",
            "coupling_torque", "dynamic_singularity", "eq14_torque",
        ],
        "errors": [
            "ConfigurationError", "CoordinateError", "DynamicSingularityError", "ModelError", "PassiveArmError",
            "UnreachableError",
        ],
        "models": [
            "Arm", "ArmFile", "PinocchioArm", "Terms", "TwoLinkArm", "load_arm", "load_urdf", "serial_chain_urdf",
        ],
        "plan": ["inverse_kinematics"],
        "progress": ["progress_bar"],
    },
)
