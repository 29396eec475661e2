"""One run of a sweep, and a chunk of them: the scenario runners and the per-worker caches."""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import warnings

import numpy as np

from ..._defaults import PTP_LAMBDA, STEP_TARGETS
from ...errors import PassiveArmError
from ...models.load import ArmFile
from ...sim.loop import DEFAULT_SUPERVISION
from ..move import move_scenario
from ..ptp import make_ptp_plan, run_plan
from ..scenarios import COMPILED_VARIANTS, VARIANTS, step_scenario, track_scenario
from .spec import COMMON_COLUMNS, METRIC_COLUMNS, SweepSpec, variant_name


def run_one(spec: SweepSpec, index: int) -> dict:
    """Run ``index`` of the sweep and its row of metrics (never raises for what happens in the run).

    Parameters
    ----------
    spec : SweepSpec
    index : int

    Returns
    -------
    dict
        One value per column of ``spec.columns`` (SI units; NaN where a metric does not exist).
    """

    params, noise_seed = spec.parameters(index)
    row = {**params, "run": index, "noise_seed": noise_seed, "stopped": "", "stop_kind": ""}
    row.update({name: math.nan for name in COMMON_COLUMNS[4:] + METRIC_COLUMNS[spec.scenario]})
    try:
        result, metrics = _RUNNERS[spec.scenario](spec.settings, params, noise_seed)
        row.update(metrics)
        seen = np.abs(result.singularity[np.isfinite(result.singularity)])
        row["min_abs_singularity"] = float(seen.min()) if seen.size else math.nan
        row["max_abs_torque"] = float(np.max(np.abs(result.tau))) if result.tau.size else math.nan
        row["stopped"] = result.stopped or ""
        row["stop_kind"] = result.stop_kind or ""
    except PassiveArmError as exc:  # refused before it ran (a plan that cannot be made, say): a row
        row["stopped"] = str(exc)
        row["stop_kind"] = "refused"
    return {name: (math.nan if row.get(name) is None else row.get(name)) for name in spec.columns}




def _variant(settings: dict, params: dict):
    variant = VARIANTS[variant_name(settings)]
    if "passive-friction" in params:
        variant = dataclasses.replace(variant, passive_coulomb=params["passive-friction"])
    return variant


def _payload(settings: dict, params: dict) -> float:
    return params.get("payload", settings.get("payload", 0.0))


def _run_move(settings: dict, params: dict, noise_seed: int):
    """A move of the sweep's URDF arm under the sweep's variant (sized for the arm; exact sensing
    for the ideal one, where the noise seed is not used)."""
    arm = _urdf_arm(settings)
    variant = _variant(settings, params)
    run = move_scenario(arm, tuple(settings["controlled"]), list(settings.get("to") or ()),
                        start=settings.get("start"), duration=float(settings.get("duration", 1.0)),
                        hold=float(settings.get("hold", 0.5)), lam=params.get("lam", settings.get("lam", 8.0)),
                        guard=float(settings.get("guard", 1e-3)), payload=_payload(settings, params),
                        engine=settings.get("engine", "native"),
                        variant=None if variant.name == "ideal" else variant, seed=noise_seed)
    return run.result, {"final_error": max(run.final_errors(arm).values())}


def _run_ptp(settings: dict, params: dict, noise_seed: int):
    """The seed arm's point-to-point move (one plan per goal, variant and gains in each worker)."""
    variant = _variant(settings, params)
    plan = _ptp_plan(tuple(settings.get("goal") or ()) or None, variant.name,
                     float(params.get("lam", settings.get("lam", PTP_LAMBDA))))
    run = run_plan(plan, variant=variant, payload=_payload(settings, params), engine=settings.get("engine", "native"),
                   seed=noise_seed, supervision=DEFAULT_SUPERVISION if settings.get("supervised") else None)
    return run.result, {"passive_error": run.passive_error, "active_error": run.active_error,
                        "brakes_on": float(run.brakes_on), "measured_passive_error": run.measured_passive_error}


def _run_step_or_track(scenario: str):
    def run_it(settings: dict, params: dict, noise_seed: int):
        common = dict(duration=float(settings.get("duration", 3.0)), lam=params.get("lam", settings.get("lam", 10.0)),
                      payload=_payload(settings, params), variant=_variant(settings, params),
                      engine=settings.get("engine", "native"), seed=noise_seed,
                      # fault-free studies run unsupervised, so the compiled engine takes them
                      supervision=DEFAULT_SUPERVISION if settings.get("supervised") else None)
        controlled = settings.get("controlled", "y")
        if scenario == "step":
            target = params.get("target", settings.get("target"))
            if target is None:
                target = STEP_TARGETS.get(controlled, STEP_TARGETS["x"])
            run = step_scenario(controlled, float(target), scale=params.get("mass-scale", 1.0),
                                window=float(settings.get("window", 0.5)), **common)
        else:
            run = track_scenario(controlled, amplitude=params.get("amplitude", settings.get("amplitude", 0.05)),
                                 **common)
        metrics = {}
        if run.metrics is not None:  # a run that stopped early has no step or tracking figures
            metrics = {k: v for k, v in run.metrics.as_dict().items() if k in METRIC_COLUMNS[scenario]}
        if scenario == "step" and not run.result.stopped:
            # How far the plant that differs from the model strays from the model's own response
            # (zero where they are the same plant).
            metrics["extra_transient"] = run.controlled_deviation if run.predicted is not None else 0.0
            metrics["compensating_deviation"] = (run.compensating_deviation
                                                 if run.compensating_deviation is not None else 0.0)
        return run.result, metrics

    return run_it


#: Each scenario's run: ``(settings, params, noise seed) -> (SimulationResult, metrics)``.
_RUNNERS = {"move": _run_move, "ptp": _run_ptp, "step": _run_step_or_track("step"),
            "track": _run_step_or_track("track")}


#: Per thread (a PinocchioArm's Pinocchio data and compiled workspace serve one thread; threads are an engine): the
#: sweep's URDF arm and point-to-point plans, built once per worker thread or process.
_LOCAL = threading.local()


def _cache(name: str) -> dict:
    cache = getattr(_LOCAL, name, None)
    if cache is None:
        cache = {}
        setattr(_LOCAL, name, cache)
    return cache


def _urdf_arm(settings: dict):
    """The sweep's URDF arm, loaded once per worker."""
    arm_file = ArmFile.from_settings(settings)
    key = json.dumps(arm_file.settings(), sort_keys=True)
    arms = _cache("arms")
    if key not in arms:
        with warnings.catch_warnings():  # what balance_inertia changed was said once, by the command
            warnings.simplefilter("ignore")
            arms[key] = arm_file.load()
    return arms[key]


def _ptp_plan(goal, variant_name: str, lam: float):
    """One plan per goal and variant in each worker (planning pre-simulates every period)."""
    key = (goal, variant_name, lam)
    plans = _cache("plans")
    if key not in plans:
        plans[key] = make_ptp_plan(goal, variant=VARIANTS[variant_name], lam=lam)
    return plans[key]


def run_chunk(spec: SweepSpec, indices, stop=None) -> list[dict]:
    """The rows of runs ``indices`` (one task of the sweep).

    Parameters
    ----------
    spec : SweepSpec
    indices : sequence of int
    stop : threading.Event, optional
        Set: the chunk ends after the run in progress (its rows are then incomplete and not kept).

    Returns
    -------
    list of dict
    """
    rows = []
    for i in indices:
        if stop is not None and stop.is_set():
            raise KeyboardInterrupt
        rows.append(run_one(spec, i))
    return rows


def compiled_runs(spec: SweepSpec) -> bool:
    """Whether a sweep's runs go to a compiled engine: the seed arm's step, track or point-to-point
    (:mod:`passivearm.sim.compiled`) or a URDF arm's move (:mod:`passivearm.sim.compiled_tree`),
    ideal, realistic or observer sensing, native engine, supervised or not.

    Parameters
    ----------
    spec : SweepSpec

    Returns
    -------
    bool
    """
    settings = spec.settings
    return (spec.scenario in ("step", "track", "ptp", "move") and variant_name(settings) in COMPILED_VARIANTS
            and settings.get("engine", "native") == "native")
