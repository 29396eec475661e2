"""The words the command line offers before any physics is loaded: each is defined here once and
imported by the module that gives it meaning, so that ``passivearm --help`` loads neither NumPy
nor the models."""

#: The elbow postures of the seed's inverse kinematics (:func:`passivearm.plan.inverse_kinematics`).
ELBOWS = ("down", "up")
#: How a point-to-point plan is made (:func:`passivearm.plan.plan_ptp`).
PLANNERS = ("auto", "periods", "optimal")
#: The seed's start: the tip at x = 0.4 m, y = 0 [m].
START_XY = (0.4, 0.0)
#: The injectable faults (:mod:`passivearm.sim.faults`), by what they act on.
SENSOR_FAULTS = ("nan", "dropout", "freeze", "spike", "bias")
MOTOR_FAULTS = ("weak-motor", "dead-motor")
BRAKE_FAULTS = ("brake-stuck-off", "brake-stuck-on", "brake-slip")
FAULT_KINDS = SENSOR_FAULTS + MOTOR_FAULTS + BRAKE_FAULTS


class SweepStopped(RuntimeError):
    """A sweep that ended before its last chunk (a worker process died); what was done is kept.

    Attributes
    ----------
    kept : int
        Runs whose rows are on disk (``resume=True`` continues from them).
    """

    def __init__(self, message: str, kept: int):
        super().__init__(message)
        self.kept = kept
