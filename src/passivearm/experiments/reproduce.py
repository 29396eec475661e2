"""``passivearm reproduce``: every experiment of the seed, ideal and realistic, with figures,
``metrics.json`` and a self-contained ``report.html``."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import time

import matplotlib.pyplot as plt
import numpy as np

from .._atomic import atomic_path
from .._defaults import STEP_TARGETS
from .._pool import WorkerPool
from ..analysis import direct_form_multiplications, eq14_multiplications, literal_eq14_multiplications, singularity_map
from ..models.two_link import TwoLinkArm
from ..viz import (
    hardware_figure,
    operation_count_figure,
    plot_response,
    ptp_figure,
    save,
    singularity_figure,
    step_figure,
    stick_diagram,
)
from .ptp import PAPER_PTP_ERROR, PAPER_PTP_STD, make_ptp_plan, ptp_repeatability, run_plan, write_repeatability
from .scenarios import (
    COMPILED_VARIANTS,
    HARDWARE,
    HARDWARE_ASSUMPTIONS,
    IDEAL,
    REALISTIC,
    START_XY,
    ramp_scenario,
    step_scenario,
    track_scenario,
)

#: The seed's hardware figures (sections 2.2, 5.2 and 5.4) [m, rad].
PAPER = {
    "step_y": 0.14e-3, "step_x": 0.08e-3, "step_y_payload": 0.24e-3, "step_x_payload": 0.18e-3,
    "ptp_passive_error": PAPER_PTP_ERROR, "ptp_repeatability_std": PAPER_PTP_STD,
}
STEP_CASES = {  # name: (controlled, target [m], payload [kg])
    "step_y": ("y", STEP_TARGETS["y"], 0.0), "step_x": ("x", STEP_TARGETS["x"], 0.0),
    "step_y_payload": ("y", STEP_TARGETS["y"], 0.5), "step_x_payload": ("x", STEP_TARGETS["x"], 0.5),
}
STEP_KEYS = ("final_error", "measured_error", "settling_time", "overshoot", "max_abs_torque")


@dataclasses.dataclass(frozen=True)
class Config:
    """How much to run: the full study, or a short one for tests."""

    step_duration: float = 3.0
    track_duration: float = 3.0
    ptp_runs: int = 100
    map_resolution: int = 501
    quick: bool = False
    #: The realistic steps as distributions: runs (noise seeds and target offsets), their length
    #: and the final window their errors are averaged over [s], and the largest target offset [m].
    spread_runs: int = 20
    spread_duration: float = 5.0
    spread_window: float = 2.0
    spread_offset: float = 2.5e-4
    #: The calibrated hardware scenario and the velocity observer: runs of each step (same
    #: duration, window and offsets as the realistic spread) and of the point-to-point move.
    hardware_runs: int = 10
    hardware_ptp_runs: int = 20


FULL = Config()
QUICK = Config(step_duration=2.5, track_duration=1.6, ptp_runs=4, map_resolution=101, quick=True, spread_runs=10,
               spread_duration=2.5, spread_window=1.0, hardware_runs=3, hardware_ptp_runs=3)


def _step_spread(controlled: str, target: float, payload: float, config: Config, variant: str = "realistic",
                 runs: int | None = None) -> dict:
    """A step as a distribution: ``runs`` (default ``spread_runs``) runs of ``variant`` with their
    own noise seeds and targets up to ``spread_offset`` beyond ``target``, errors over the last
    ``spread_window``."""
    spread = _spread_of("step", {"target": (target, target + config.spread_offset)},
                        {"controlled": controlled, "variant": variant, "duration": config.spread_duration,
                         "payload": payload, "window": config.spread_window}, ("final_error", "measured_error"), config,
                        runs, engine="threads" if variant in COMPILED_VARIANTS else "serial")
    spread.update(duration=config.spread_duration, window=config.spread_window)
    return spread


def _hardware_entry(spread: dict) -> dict:
    """metrics.json's ``"hardware"`` entry of a step from its distribution (issue 14's keys)."""
    true, seen = spread["final_error"] or {}, spread["measured_error"] or {}
    return {"final_error": true.get("median"), "measured_error": seen.get("median"), "p10": seen.get("p10"),
            "p90": seen.get("p90"), "runs": spread["finished"], "stopped_runs": spread["runs"] - spread["finished"],
            "measured_errors": seen.get("values", [])}


def _track_spread(controlled: str, config: Config) -> dict:
    """The realistic tracking as a distribution: noise seeds and triangle heights up to
    ``spread_offset`` above the nominal 0.05 m."""
    return _spread_of("track", {"amplitude": (0.05, 0.05 + config.spread_offset)},
                      {"controlled": controlled, "realistic": True, "duration": config.track_duration},
                      ("rms_error", "measured_rms_error"), config)


def _spread_of(scenario: str, vary: dict, settings: dict, columns, config: Config, runs: int | None = None,
               engine: str = "threads") -> dict:
    """Median and 10th/90th percentiles of ``columns`` over ``runs`` (default ``config.spread_runs``)
    runs of a sweep (threads over the compiled engine; runs on the Python loop go serially, in a
    worker process of :func:`_beside`)."""
    from .sweep import SweepSpec, sweep

    spec = SweepSpec(scenario, vary, runs=runs or config.spread_runs, seed=2026, settings=settings)
    table = sweep(spec, engine=engine)
    done = table[table["stopped"] == ""]
    (name, (low, high)), = vary.items()
    spread = {"runs": len(table), "finished": len(done), "varied": name, "offsets": [0.0, high - low], "seed": 2026}
    for column in columns:
        values = done[column].to_numpy()
        spread[column] = ({"median": float(np.median(values)), "p10": float(np.percentile(values, 10)),
                           "p90": float(np.percentile(values, 90)), "values": values.tolist()}
                          if len(values) else None)
    return spread


def _hardware_ptp(config: Config) -> dict:
    """The calibrated hardware scenario's point-to-point study (the Python loop: stick-slip)."""
    study = ptp_repeatability(make_ptp_plan(variant=HARDWARE), runs=config.hardware_ptp_runs, variant=HARDWARE)
    return study.as_dict()


def _beside(pool: WorkerPool, config: Config) -> dict:
    """Start the studies that run on the Python loop (the hardware scenario's: drives and stick-slip
    friction) on the pool's workers, while this process runs the rest: ``{key: future}``."""
    futures = {}
    for name, (controlled, target, payload) in STEP_CASES.items():
        futures[(name, "hardware")] = pool.submit(_step_spread, controlled, target, payload, config, "hardware",
                                                  config.hardware_runs)
    futures["ptp"] = pool.submit(_hardware_ptp, config)
    return futures  # the workers work through the queue; results are collected as they are needed


def _finite(value):
    return None if value is None or not math.isfinite(value) else float(value)


class _Progress:
    def __init__(self, total: int, stream):
        self.total, self.done, self.stream = total, 0, stream
        self.start = time.perf_counter()

    def __call__(self, label: str):
        self.done += 1
        if callable(self.stream):  # a progress bar: bar(done, total)
            self.stream(self.done, self.total)
        elif self.stream is not None:
            elapsed = time.perf_counter() - self.start
            print(f"[{self.done:2d}/{self.total}] {elapsed:6.1f} s  {label}", file=self.stream, flush=True)


def _write_json(path: pathlib.Path, data) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(json.dumps(data, indent=2) + "\n")


def reproduce(out, *, config: Config = FULL, progress=None, extra=()) -> dict:
    """Run every experiment, write figures, ``metrics.json`` and ``report.html`` into ``out``.

    Parameters
    ----------
    out : path
        Output folder (created).
    config : Config
        ``FULL`` (the default) or ``QUICK``.
    progress : text stream or callable, optional
        Where to report each finished task: a stream gets a line each, a callable
        ``progress(done, total)`` (a progress bar) a call.
    extra : sequence of callables
        ``task(out, config) -> (metrics key, metrics dict, [figure entries])`` run after the seed's
        experiments (the beyond-the-seed studies).

    Returns
    -------
    dict
        The metrics written to ``metrics.json``.
    """
    # A signal or an error stops the workers at once (passivearm._pool), not after their queue.
    with WorkerPool(min(2, os.cpu_count() or 1)) as pool:
        return _reproduce(pathlib.Path(out), config, progress, extra, pool)


def _reproduce(out: pathlib.Path, config: Config, progress, extra, pool: WorkerPool) -> dict:
    from ..report import write_report

    out.mkdir(parents=True, exist_ok=True)
    tick = _Progress(12 + len(extra), progress)
    metrics: dict = {"units": "SI: m, s, rad, N m", "config": dataclasses.asdict(config)}
    figures = []  # (file, caption)
    beside = _beside(pool, config)

    # Fig. 5 and section 5.4: step responses, ideal and realistic, with and without the payload.
    for name, (controlled, target, payload) in STEP_CASES.items():
        runs = {v.name: step_scenario(controlled, target, duration=config.step_duration, payload=payload, variant=v)
                for v in (IDEAL, REALISTIC)}
        entry = {}
        for variant, run in runs.items():
            values = run.metrics.as_dict() if run.metrics else {}
            entry[variant] = {key: values.get(key) for key in STEP_KEYS}
            if run.compensating_deviation is not None:
                entry[variant]["compensating_deviation"] = run.compensating_deviation
        entry["paper"] = {"final_error": PAPER[name]}
        entry["realistic_spread"] = _step_spread(controlled, target, payload, config)
        metrics[name] = entry
        ideal = runs["ideal"]
        payload_text = f", unmodelled {payload:g} kg tip weight" if payload else ""
        fig = step_figure(ideal.result, controlled, ideal.compensating, overlay=runs["realistic"].result,
                          overlay_label="(realistic)",
                          title=f"step {controlled} -> {target:g} m{payload_text} (seed Fig. 5{', sec. 5.4' if payload else ''})")
        save(fig, out / f"{name}.png")
        figures.append((f"{name}.png", f"Step response, {controlled} controlled{payload_text}: ideal (solid), "
                                       f"realistic (thin), reference dotted. Torque and compensating {ideal.compensating} below."))
        tick(f"step {name}")

    # Fig. 6: triangle tracking.
    for controlled in ("y", "x"):
        runs = {v.name: track_scenario(controlled, duration=config.track_duration, variant=v) for v in (IDEAL, REALISTIC)}
        metrics[f"tracking_{controlled}"] = {k: run.metrics.as_dict() for k, run in runs.items()}
        metrics[f"tracking_{controlled}"]["realistic_spread"] = _track_spread(controlled, config)
        fig, ax = plt.subplots(figsize=(6.6, 3.8), constrained_layout=True)
        plot_response(runs["ideal"].result, [controlled], ax=ax)
        ax.plot(runs["realistic"].result.t, runs["realistic"].result.coordinate(controlled), lw=0.9, alpha=0.8,
                label=f"{controlled} (realistic)")
        ax.legend(fontsize=8)
        ax.set_title(f"tracking of a triangle reference, {controlled} controlled (seed Fig. 6)")
        save(fig, out / f"tracking_{controlled}.png")
        figures.append((f"tracking_{controlled}.png", f"Fig. 6: {controlled} follows the constant-velocity triangle "
                                                      "(dotted) except just after the velocity jumps."))
        tick(f"tracking {controlled}")

    # Fig. 7: constant-velocity y with the initial acceleration done braked.
    ramp = ramp_scenario()
    metrics["ramp_y"] = {"ideal": ramp.metrics.as_dict() if ramp.metrics else None}
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6), constrained_layout=True)
    stick_diagram(TwoLinkArm(), ramp.result, every=0.06, ax=axes[0], title="motion while y rises at 0.1 m/s (seed Fig. 7)")
    plot_response(ramp.result, ["y"], ax=axes[1])
    axes[1].set_title("y and its ramp (psi braked until 0.3 s)")
    save(fig, out / "fig7_ramp.png")
    figures.append(("fig7_ramp.png", "Fig. 7: stick diagram while y tracks a constant velocity; the first 0.3 s "
                                     "accelerate phi with the passive joint braked."))
    tick("Fig. 7 ramp")

    # Fig. 2 and section 2.2: point-to-point, ideal and realistic, and the repeatability study.
    ptp_metrics = {}
    for variant in (IDEAL, REALISTIC):
        plan = make_ptp_plan(variant=variant)
        run = run_plan(plan, variant=variant)
        if variant is IDEAL:
            ptp_metrics["ideal"] = {"passive_error": run.passive_error, "repeatability_std": 0.0, "runs": 1,
                                    "active_error": run.active_error, "brakes_on": run.brakes_on}
            fig, ax = plt.subplots(figsize=(5.8, 5.6), constrained_layout=True)
            stick_diagram(plan.arm, run.result, every=0.08, ax=ax, title="point-to-point positioning (seed Fig. 2)")
            save(fig, out / "fig2_ptp_stick.png")
            save(ptp_figure(run.result, plan, title="point-to-point: the three periods (ideal)"), out / "ptp_joints.png")
            figures.append(("fig2_ptp_stick.png", "Fig. 2: point-to-point move from x = 0.4 m, y = 0 to "
                                                  f"phi = {plan.goal[0]:.2f}, psi = {plan.goal[1]:.2f} rad."))
            figures.append(("ptp_joints.png", "The three periods of section 2.2: brakes on, released while psi moves "
                                              "through coupling, on again while phi is positioned."))
            tick("PTP ideal")
        else:
            study = ptp_repeatability(plan, runs=config.ptp_runs, variant=variant)
            ptp_metrics["realistic"] = study.as_dict()
            write_repeatability(study, out / "ptp_repeatability.png",
                                title=f"final passive joint error over {study.runs} realistic runs")
            figures.append(("ptp_repeatability.png", f"{study.runs} runs with different noise seeds against the "
                                                     "seed's hardware accuracy and repeatability."))
            tick(f"PTP repeatability ({study.runs} runs)")
    ptp_metrics["paper"] = {"passive_error": PAPER["ptp_passive_error"], "repeatability_std": PAPER["ptp_repeatability_std"]}
    metrics["ptp"] = ptp_metrics

    # Fig. 8: dynamic singular points over the workspace.
    smap = singularity_map(TwoLinkArm(), resolution=config.map_resolution)
    metrics["singularity_map"] = smap.complementarity()
    save(singularity_figure(smap, start=START_XY), out / "fig8_singularity.png")
    figures.append(("fig8_singularity.png", "Fig. 8: dynamic singular points for y (a) and x (b) control; the two "
                                            "sets of curves alternate, so where one coordinate is not controllable "
                                            "the other is."))
    tick("Fig. 8 singularity map")

    # Operation count of eq. (14).
    table = []
    for n in range(2, 9):
        r = math.ceil(n / 2)
        table.append({"n": n, "r": r, "seed_formula": eq14_multiplications(n, r),
                      "literal_eq14": literal_eq14_multiplications(n, r), "direct_form": direct_form_multiplications(n, r)})
    metrics["operation_count"] = table
    save(operation_count_figure(table), out / "operation_count.png")
    figures.append(("operation_count.png", "Multiplications per control step: the seed's formula for eq. (14), "
                                           "our count of eq. (14) as written, and the direct form we compute."))
    tick("operation count")

    # The velocity observer (compiled, here) and the calibrated hardware scenario (from the workers).
    for name, (controlled, target, payload) in STEP_CASES.items():
        metrics[name]["observer_spread"] = _step_spread(controlled, target, payload, config, "observer",
                                                        config.hardware_runs)
        metrics[name]["hardware"] = _hardware_entry(beside[(name, "hardware")].result())
    metrics["ptp"]["hardware"] = beside["ptp"].result()
    save(hardware_figure({name: metrics[name] for name in STEP_CASES}, PAPER), out / "hardware.png")
    figures.append(("hardware.png", "The four steps as the encoders see them, run by run: realistic, realistic "
                                    "with the velocity observer, and the calibrated hardware scenario, against "
                                    "the seed's hardware figure of each (red)."))
    tick("observer and hardware scenario")

    for task in extra:
        key, entry, new_figures = task(out, config)
        metrics[key] = entry
        figures.extend(new_figures)
        tick(key)

    metrics["assumptions"] = assumptions()
    metrics["hardware_assumptions"] = dict(HARDWARE_ASSUMPTIONS)
    _write_json(out / "metrics.json", _clean(metrics))
    write_report(out / "report.html", metrics, figures, out)
    return metrics


def assumptions() -> dict:
    """The "realistic" variant in words and numbers (also in the guide)."""
    s, a = REALISTIC.sensors, REALISTIC.actuator
    return {
        "encoders_counts_per_rev": {"phi (active, 2000 lines x4 on the motor, 1:100 harmonic drive)": s.counts_per_rev[0],
                                    "psi (passive, 2048 lines x4 on the joint)": s.counts_per_rev[1]},
        "velocity": f"backward difference of encoder positions over one 2 ms sample, first-order low-pass {s.velocity_cutoff_hz:g} Hz",
        "torque_noise_std_Nm": a.torque_noise,
        "torque_limit_Nm": a.torque_limit,
        "passive_coulomb_friction_Nm": REALISTIC.passive_coulomb,
        "sample_period_s": 0.002,
        "controller_model": "Table 1 exactly (the plant adds the payload and the friction it does not know)",
    }


def _clean(value):
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _finite(float(value))
    return value
