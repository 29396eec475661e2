"""Maps of dynamic singular points: the seed's Fig. 8 over the workspace, or any arm's over two joints."""

from __future__ import annotations

import dataclasses
import pathlib

from .. import _checks
from ..analysis import JointSingularityMap, SingularityMap, joint_singularity_map, singularity_map
from ..errors import ConfigurationError
from ..models.two_link import TwoLinkArm
from ..plan.ik import ELBOWS
from .scenarios import START_XY

#: Grid points per axis when none is asked: the seed's map, and a map over two joints.
SEED_MAP_RESOLUTION, JOINT_MAP_RESOLUTION = 501, 121


@dataclasses.dataclass(frozen=True)
class MapRun:
    """A singularity map and what it shows.

    Attributes
    ----------
    map : SingularityMap or JointSingularityMap
    """

    map: SingularityMap | JointSingularityMap

    def summary(self) -> list[str]:
        """The map in lines for people: the seed map's complementarity numbers, or the joint map's line.

        Returns
        -------
        list of str
        """
        if isinstance(self.map, JointSingularityMap):
            return [f"  {self.map.summary()}"]
        return [f"  {key}: {value:.4g}" for key, value in self.map.complementarity().items()]

    def write(self, out) -> list:
        """Write ``singularity_map.png`` into the folder ``out``.

        Parameters
        ----------
        out : str or pathlib.Path
            An existing folder.

        Returns
        -------
        list of pathlib.Path
            The file written.
        """
        from ..viz import joint_singularity_figure, save, singularity_figure

        figure = (joint_singularity_figure(self.map) if isinstance(self.map, JointSingularityMap)
                  else singularity_figure(self.map, start=START_XY))
        return [save(figure, pathlib.Path(out) / "singularity_map.png")]


def map_study(arm=None, controlled=None, joints=None, *, base=None, resolution: int | None = None,
              elbow: str = "down", payload: float = 0.0) -> MapRun:
    """The seed arm's map over the workspace (``arm`` None: :func:`~passivearm.analysis.singularity_map`),
    or ``arm``'s for ``controlled`` over two ``joints``
    (:func:`~passivearm.analysis.joint_singularity_map`), with a tip ``payload`` [kg].

    Parameters
    ----------
    arm : Arm, optional
    controlled : sequence of str, optional
        With ``arm``: the r controlled coordinates.
    joints : (2,) sequence of str, optional
        With ``arm``: the two joints swept.
    base : (n,) array_like, optional
        With ``arm``: the other joints' posture (default ``arm.limits.home()``).
    resolution : int, optional
        Grid points per axis (default :data:`SEED_MAP_RESOLUTION` or :data:`JOINT_MAP_RESOLUTION`).
    elbow : {"down", "up"}
        The seed map's posture.
    payload : float

    Returns
    -------
    MapRun

    Raises
    ------
    ConfigurationError
        ``controlled``, ``joints`` or ``base`` without an arm, a bad elbow or payload (and what the
        maps refuse).
    """
    if elbow not in ELBOWS:
        raise ConfigurationError(f"elbow must be one of {list(ELBOWS)}, got {elbow!r}")
    payload = _checks.finite_scalar(payload, "payload", nonnegative=True)
    if arm is None and (controlled is not None or joints is not None or base is not None):
        raise ConfigurationError("controlled, joints and base go with an arm (the seed's map is over the workspace)")
    if arm is None:
        return MapRun(singularity_map(TwoLinkArm(payload=payload), resolution=resolution or SEED_MAP_RESOLUTION,
                                      elbow=elbow))
    _checks.arm(arm)
    return MapRun(joint_singularity_map(arm.with_payload(payload) if payload else arm, controlled, joints, base=base,
                                        resolution=resolution or JOINT_MAP_RESOLUTION))
