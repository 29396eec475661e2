"""The loop's watchdog: a thread of its own that makes the arm safe while the loop hangs.

A driver call that never returns (a stalled bus, an event that never comes, a clock that stops
inside ``wait_until``) holds the loop, and with it the last torque and released brakes, for as
long as it hangs; nothing the loop does afterwards undoes what the arm did meanwhile. The watchdog
runs beside the loop: before each driver call and its own computation the loop says what it is
doing and how long that may take (:meth:`Watchdog.enter`); when a call overstays its due by the
bound, the watchdog calls the driver's ``emergency_stop()`` from its own thread (zero torque and
every brake, as a drive's safe-torque-off and brake relay do), once, and the loop stops when the
call returns, naming it and how long it hung. libfranka's and ros2_control's controller managers
stop an arm whose loop misses its deadlines in the same way.

The watchdog needs the interpreter: a driver call that blocks in C without releasing the GIL
holds the watchdog too. A hardware watchdog (the drives' own communication timeout, which every
EtherCAT or CAN drive has) is the layer below this one and should be set as well.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time

#: The clock the watchdog measures the loop on: the computer's, whatever the driver's clock says.
monotonic = time.monotonic


@dataclasses.dataclass(frozen=True)
class Hang:
    """A driver call (or the loop's own computation) that overstayed its due.

    Attributes
    ----------
    call : str
        What the loop was in: ``"read()"``, ``"write_torques()"``, ``"set_brakes()"``,
        ``"wait_until()"``, ``"now()"`` or ``"the controller"``.
    bound : float
        How long past its due the call may run before the watchdog acts [s].
    stopped_after : float
        When the watchdog acted, from the start of the call [s].
    stop : str
        What the watchdog did, for people (the emergency stop called, failed, or impossible).
    safe : bool
        Whether the emergency stop went through (zero torque and every brake, by the driver).
    """

    call: str
    bound: float
    stopped_after: float
    stop: str
    safe: bool


class WatchdogTripped(Exception):
    """Raised in the loop at its next step after the watchdog acted; ``hang`` says what hung."""

    def __init__(self, hang: Hang, lasted: float):
        super().__init__(hang.call)
        self.hang, self.lasted = hang, lasted

    def what(self) -> str:
        """The stop's sentence: the call, how long it hung, what the watchdog did."""
        hang = self.hang
        return (f"{hang.call} hung for {self.lasted:.3f} s (the watchdog's bound is {hang.bound * 1e3:.3g} ms past its "
                f"due); {hang.stop}")


class Watchdog:
    """Watches one run of the loop from a daemon thread.

    Parameters
    ----------
    emergency_stop : callable or None
        The driver's ``emergency_stop()`` (None: the watchdog can only say what hung, afterwards).
    bound : float
        How long a call may run past its due before the watchdog acts [s].

    Notes
    -----
    Use it as a context manager around the run. :meth:`enter` costs a clock reading and two
    attribute writes; the thread wakes every quarter of the bound (at most every 20 ms).
    """

    def __init__(self, emergency_stop, bound: float):
        self.emergency_stop, self.bound = emergency_stop, float(bound)
        self.call, self.since, self.deadline = "the loop", monotonic(), math.inf
        self.hang: Hang | None = None
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="passivearm-watchdog", daemon=True)
        self._poll = min(max(self.bound / 4.0, 5e-4), 0.02)

    def __enter__(self) -> Watchdog:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._done.set()
        self._thread.join()

    def enter(self, call: str, due: float = 0.0) -> None:
        """The loop is about to be in ``call``, which may take ``due`` seconds (a wait until the next
        sample instant) plus the bound. Raises :class:`WatchdogTripped` if the watchdog acted while
        the loop was in its previous call."""
        now = monotonic()
        if self.hang is not None:
            raise self.tripped()
        self.call, self.since, self.deadline = call, now, now + due + self.bound

    def idle(self) -> None:
        """Out of the loop (the run ended): nothing is watched any more."""
        if self.hang is not None:
            raise self.tripped()
        self.deadline = math.inf

    def tripped(self) -> WatchdogTripped:
        """What the loop raises after the watchdog acted: the hang, and how long the call has lasted."""
        return WatchdogTripped(self.hang, monotonic() - self.since)

    def _watch(self) -> None:
        while not self._done.wait(self._poll):
            now = monotonic()
            if now > self.deadline and self.hang is None:
                self.hang = self._stop(self.call, now - self.since)
                return

    def _stop(self, call: str, after: float) -> Hang:
        if self.emergency_stop is None:
            return Hang(call, self.bound, after, "nothing could stop the arm meanwhile (the driver has no "
                        "emergency_stop()): the motors held their last torque and the brakes their state", False)
        try:
            self.emergency_stop()
        except BaseException as exc:  # noqa: BLE001 - what failed is the record's
            return Hang(call, self.bound, after, f"the watchdog's emergency_stop() failed after {after * 1e3:.3g} ms "
                        f"({type(exc).__name__}: {exc}): the motors may have held their last torque and the brakes "
                        f"their state", False)
        return Hang(call, self.bound, after, f"the watchdog called emergency_stop() after {after * 1e3:.3g} ms "
                    f"(torque off and every brake engaged by the driver)", True)


class Unwatched:
    """No watchdog (a simulated arm, whose clock is not the computer's, or ``watchdog=None``)."""

    hang = None

    def enter(self, call: str, due: float = 0.0) -> None:
        pass

    def idle(self) -> None:
        pass


NO_WATCHDOG = Unwatched()
