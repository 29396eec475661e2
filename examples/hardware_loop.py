"""The controller on an arm through ArmIO: the guide's hardware-loop page (docs/sphinx/guide/faults_hardware.md), runnable.

`MyArm` stands for your drivers; here it wraps the simulator (`SimulatedArm`) so that the script
runs anywhere. On hardware, implement the five methods over your encoder, motor and brake
drivers with a real-time clock, and ``emergency_stop`` over the drives' safe-torque-off and the
brakes' relay (the loop's watchdog calls it from its own thread when a driver call hangs);
everything else stays as it is.

Run: ``.venv/bin/python examples/hardware_loop.py``
"""

from __future__ import annotations

from passivearm.experiments import make_ptp_plan
from passivearm.safety import SimulatedArm, Supervision, run_loop
from passivearm.sim import make_plant


class MyArm:
    """Your drivers behind the ArmIO protocol (here: the simulator)."""

    simulated = True                     # this stand-in runs on the simulator's clock: delete on hardware

    def __init__(self, arm, q0, faults=()):
        self._sim = SimulatedArm(make_plant(arm), q0, faults=faults)

    def read(self):                      # encoder positions [rad] and velocities [rad/s]
        return self._sim.read()

    def write_torques(self, tau):        # order of arm.active [N m]
        self._sim.write_torques(tau)

    def set_brakes(self, engaged):       # one bool per passive joint, True = engaged
        self._sim.set_brakes(engaged)

    def now(self):                       # on hardware: time.monotonic()
        return self._sim.now()

    def wait_until(self, t):             # on hardware: sleep (or spin) until the clock reads t
        self._sim.wait_until(t)

    def emergency_stop(self):            # from any thread: zero torque, every brake (STO input, brake relay)
        self._sim.emergency_stop()


def main(faults=()):
    plan = make_ptp_plan(None)                       # the seed's point-to-point move: brakes, periods
    io = MyArm(plan.arm, plan.q0, faults)
    record = run_loop(io, plan.arm, plan.phases(), dt=0.002, supervision=Supervision())
    print(f"{len(record.t)} samples; timing {record.timing}")
    print(f"ended: {record.stopped or 'as planned'}; brakes {io._sim.brakes}, torques {io._sim.tau}")
    return record


if __name__ == "__main__":
    main()
    main(faults=["freeze:psi@0.4"])                  # the passive encoder freezes mid-move
