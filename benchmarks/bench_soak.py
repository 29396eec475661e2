"""A long shift of the hardware loop: memory and lateness over 10^6 samples of ``run_loop``.

The seed's supervised y step held for the whole shift, over a :class:`SimulatedArm` put on the
computer's clock (``now`` is ``time.monotonic``, ``wait_until`` spins to the deadline and then
steps the simulation one period, as an arm whose bus is free), its record written to a CSV file
as it goes (``record_to``). Each 10^5 samples the process's resident memory is read
(``/proc/self/statm``); every sample's lateness is the record's.

Printed, each against a stated reference measured in this process:
- resident memory after each 10^5 samples, and its growth over the shift against the growth of
  the same loop keeping its record in memory for 10^5 samples (target: flat, the ratio near 0);
- lateness p50, p99, p99.9 and max against the period, the overruns (samples a period late).

The default period is 0.25 ms (4 kHz: the 10^6 samples take about 250 s), so that a shift's worth
of samples fits a benchmark run; the period check is off (a shared machine delays a sample now and
then; the loop's own limit of 5 periods late stays). Run on a quiet machine:
``.venv/bin/python benchmarks/bench_soak.py [--samples N] [--dt S]``
"""

from __future__ import annotations

import argparse
import os
import pathlib
import tempfile
import time

import numpy as np

from passivearm import TwoLinkArm
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments import seed_start
from passivearm.plan import Step
from passivearm.safety import SimulatedArm, Supervision, run_loop
from passivearm.sim import Phase, make_plant

PAGE = os.sysconf("SC_PAGE_SIZE")
EVERY = 100_000


def resident() -> int:
    """This process's resident memory [bytes]."""
    with open("/proc/self/statm") as stream:
        return int(stream.read().split()[1]) * PAGE


class WallClockArm(SimulatedArm):
    """The simulated arm on the computer's clock; its memory read every :data:`EVERY` samples."""

    simulated = False

    def __init__(self, *args, samples: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.memory, self.waits = [], 0
        self.late = np.zeros(samples + 1)  # each wait's lateness as the driver sees it [s], allocated up front

    def now(self):
        return time.monotonic()

    def wait_until(self, t):
        now = time.monotonic()
        while now < t:
            now = time.monotonic()
        self.late[self.waits] = now - t
        super().wait_until(self.clock + self.dt)
        self.waits += 1
        if self.waits % EVERY == 0:
            self.memory.append((self.waits, resident()))


def shift(samples: int, dt: float, record_to=None):
    arm = TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), dt=dt)
    io = WallClockArm(make_plant(arm), seed_start(arm), dt=dt, samples=samples)
    before = resident()
    record = run_loop(io, arm, [Phase(samples * dt, controller, (False,), "hold")], dt=dt,
                      supervision=Supervision(period_tolerance=None), record_to=record_to)
    return record, before, io.memory, io.late[:io.waits]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--dt", type=float, default=0.00025)
    args = parser.parse_args()
    shift(1000, args.dt)  # everything loaded and compiled once
    in_memory, start, _, _ = shift(EVERY, args.dt)
    grown_in_memory = resident() - start  # what 10^5 samples kept in memory cost
    del in_memory
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "shift.csv"
        began = time.perf_counter()
        record, start, memory, late = shift(args.samples, args.dt, path)
        took = time.perf_counter() - began
        size = path.stat().st_size
    timing = record.timing
    print(f"{timing['samples']} samples at dt = {args.dt * 1e3:g} ms in {took:.0f} s; stopped: {record.stopped}")
    print(f"record file {size / 1e6:.0f} MB; {len(record.t)} samples held in memory at the end")
    print("resident memory [MB] after N samples: "
          + ", ".join(f"{n // 1000}k {rss / 1e6:.1f}" for n, rss in memory))
    growth = memory[-1][1] - memory[0][1] if len(memory) > 1 else 0
    print(f"growth from {memory[0][0] // 1000}k to {memory[-1][0] // 1000}k samples: {growth / 1e6:.2f} MB; "
          f"the in-memory record grew {grown_in_memory / 1e6:.1f} MB over 10^5 samples "
          f"(ratio, per sample: {growth / max(1, memory[-1][0] - memory[0][0]) / (grown_in_memory / EVERY):.3f})")
    p50, p99, p999 = (np.percentile(late, p) * 1e6 for p in (50, 99, 99.9))
    print(f"lateness of every sample (the driver's clock at the wait's end): p50 {p50:.1f} us, p99 {p99:.1f} us, "
          f"p99.9 {p999:.1f} us against the period {args.dt * 1e6:.0f} us")
    print(f"lateness over the shift (the record's timing): max {timing['max_lateness'] * 1e6:.0f} us ({timing['max_lateness'] / args.dt:.2f} "
          f"periods), mean {timing['mean_lateness'] * 1e6:.1f} us, overruns {timing['overruns']}")


if __name__ == "__main__":
    main()
