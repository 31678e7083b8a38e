# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What a study is: its spec (YAML or the command line), checked, and the trials it expands to.

A ``StudySpec`` is a grid over wearers × plant back ends × payloads × controllers (× estimators
for AGC, × GC's errors for GC) × sensor presets × sensor seeds × references, optionally a random
``sample`` of it. ``trials`` expands it, in a fixed order, into ``StudyTrial``s: one
``TrialConfig`` each (in-process, lockstep), its wearer, and ``key``, the hash of all of it,
which names its row.

``check`` refuses a spec before anything runs, with the field in the message
(``SpecError('payloads: 30 kg is outside [0, 25] kg')``). Nothing here imports rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any

from exosuit_control.control.controllers import MODES
from exosuit_control.control.estimators import ESTIMATOR_KINDS
from exosuit_control.params.common import PAYLOAD_RANGE
from exosuit_control.trials.config import GC_ERROR_RANGE, TrialConfig
from exosuit_sim.arm import ArmParams
from exosuit_sim.plant_backend import PLANT_MODELS
from exosuit_sim.population import average_arm, sample_wearers, Wearer
from exosuit_sim.reference import REFERENCE_KINDS
from exosuit_sim.sensors import SENSOR_PRESETS
import numpy as np

KEY_VERSION = 2
"""Part of every trial's key: raised when what a row holds changes, so old rows don't match."""
ARM_FIELDS = ('forearm_mass', 'forearm_length', 'com_distance', 'wrist_distance', 'inertia')
"""The ``ArmParams`` fields a wearer sets on the plant (and GC is told the average of)."""
BAG_CHOICES = ('none', 'failed', 'all')


class SpecError(ValueError):
    """A study spec that cannot run; the message starts with the field's name."""


@dataclass(frozen=True)
class StudySpec:
    """A study: the grid (and sample) of trials to run. Field names are the YAML keys."""

    wearers: int = 0
    """Simulated wearers drawn from the population (0: the paper's arm, Table 2, alone)."""
    seed: int = 0
    """The population's seed (and the ``sample``'s)."""
    plants: tuple[str, ...] = (PLANT_MODELS[0],)
    """The plant's back ends (``exosuit_sim.plant_backend.PLANT_MODELS``), one trial each.
    ``opensim_arm26`` is arm26's one arm: a population of wearers runs on ``rigid_1dof``."""
    payloads: tuple[float, ...] = (0.0,)
    controllers: tuple[str, ...] = ('gc', 'agc')
    estimators: tuple[str, ...] = ('least_squares',)
    """AGC's estimators (one AGC trial each; unassisted and GC run once)."""
    sensors: tuple[str, ...] = ('ideal',)
    seeds: tuple[int, ...] = (0,)
    """The sensor noise's seeds (one trial each)."""
    gc_errors: tuple[float, ...] = (0.0,)
    """GC's m_e and l_c are off by this fraction of what it is told (one GC trial each)."""
    references: tuple[str, ...] = ('flex',)
    duration: float = 4.0
    """Each trial's length, s of sim time."""
    rate: float = 1000.0
    """Sample and control rate, Hz."""
    sample: int = 0
    """Run a random sample of this many of the grid's trials (0: all of them)."""

    def to_json(self) -> dict[str, object]:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


SPEC_FIELDS = {f.name: f for f in fields(StudySpec)}
_LISTS = {'plants': str, 'payloads': float, 'controllers': str, 'estimators': str, 'sensors': str,
          'seeds': int, 'gc_errors': float, 'references': str}
_SCALARS = {'wearers': int, 'seed': int, 'duration': float, 'rate': float, 'sample': int}


def _typed(name: str, value: object, kind: type) -> str | int | float:
    if kind is str:
        if not isinstance(value, str):
            raise SpecError(f'{name}: expected a name, got {value!r}')
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f'{name}: expected a number, got {value!r}')
    if kind is int:
        if float(value) != int(value):
            raise SpecError(f'{name}: expected a whole number, got {value!r}')
        return int(value)
    if not math.isfinite(float(value)):
        raise SpecError(f'{name}: expected a finite number, got {value!r}')
    return float(value)


def spec_from_mapping(doc: Mapping[str, object]) -> StudySpec:
    """Return the checked spec a mapping (a YAML file's) gives; SpecError naming the field."""
    if not isinstance(doc, Mapping):
        raise SpecError(f'the spec must be a mapping of field: value, got {type(doc).__name__}')
    unknown = sorted(str(k) for k in doc if k not in SPEC_FIELDS)
    if unknown:
        raise SpecError(f'{unknown[0]}: not a study field (the fields: '
                        f'{", ".join(SPEC_FIELDS)})')
    values: dict[str, Any] = {}
    for name, value in doc.items():
        if name in _LISTS:
            items = value if isinstance(value, (list, tuple)) else [value]
            values[name] = tuple(_typed(name, v, _LISTS[name]) for v in items)
        else:
            values[name] = _typed(name, value, _SCALARS[name])
    return check(StudySpec(**values))


def load_spec(path: Path) -> StudySpec:
    """Return the checked spec in the YAML file ``path``."""
    import yaml

    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise SpecError(f'spec: cannot read {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise SpecError(f'spec: {path} is not YAML: {exc}') from None
    return spec_from_mapping(doc or {})


def _choices(name: str, values: Sequence[str], allowed: Sequence[str]) -> None:
    if not values:
        raise SpecError(f'{name}: needs at least one value')
    for value in values:
        if value not in allowed:
            raise SpecError(f'{name}: {value!r} is not one of {", ".join(allowed)}')


def check(spec: StudySpec) -> StudySpec:
    """Return ``spec`` if it can run; otherwise SpecError naming the field."""
    if spec.wearers < 0:
        raise SpecError(f'wearers: must be >= 0, got {spec.wearers}')
    if spec.seed < 0:
        raise SpecError(f'seed: must be >= 0, got {spec.seed}')
    _choices('plants', spec.plants, PLANT_MODELS)
    if spec.wearers and any(plant != PLANT_MODELS[0] for plant in spec.plants):
        raise SpecError(f'plants: {", ".join(p for p in spec.plants if p != PLANT_MODELS[0])} '
                        "has one arm of its own (arm26's mass properties), not a wearer's: "
                        f'wearers run on {PLANT_MODELS[0]} only (wearers: 0 for the others)')
    if not spec.payloads:
        raise SpecError('payloads: needs at least one value')
    for payload in spec.payloads:
        low, high = PAYLOAD_RANGE  # arm_plant's payload_mass
        if not low <= payload <= high:
            raise SpecError(f'payloads: {payload:g} kg is outside [{low:g}, {high:g}] kg')
    _choices('controllers', spec.controllers, MODES)
    _choices('estimators', spec.estimators, ESTIMATOR_KINDS)
    _choices('sensors', spec.sensors, tuple(SENSOR_PRESETS))
    _choices('references', spec.references, REFERENCE_KINDS)
    if not spec.seeds:
        raise SpecError('seeds: needs at least one value')
    for seed in spec.seeds:
        if seed < 0:
            raise SpecError(f'seeds: must be >= 0, got {seed}')
    if not spec.gc_errors:
        raise SpecError('gc_errors: needs at least one value')
    for error in spec.gc_errors:
        low, high = GC_ERROR_RANGE
        if not low <= error <= high:
            raise SpecError(f'gc_errors: {error:g} is outside [{low:g}, {high:g}]')
    if not 0.0 < spec.duration <= 600.0:
        raise SpecError(f'duration: must be in (0, 600] s, got {spec.duration:g}')
    if not 1.0 <= spec.rate <= 10000.0:
        raise SpecError(f'rate: must be in [1, 10000] Hz, got {spec.rate:g}')
    if spec.duration * spec.rate < 2.0:
        raise SpecError(f'duration: {spec.duration:g} s at {spec.rate:g} Hz is under two steps')
    if spec.sample < 0:
        raise SpecError(f'sample: must be >= 0, got {spec.sample}')
    return spec


@dataclass(frozen=True)
class StudyTrial:
    """One trial of a study: where it sits, who wears the suit, and the trial itself."""

    index: int
    """Its place in the grid's order (the table's order)."""
    wearer: int
    """The wearer's index in the population (-1: the paper's arm)."""
    config: TrialConfig
    sex: str = ''
    stature_m: float = math.nan
    body_mass_kg: float = math.nan
    sigma_distance: float = 0.0
    """(σ − σ̄)/σ̄ without payload: how far the wearer is from the arm GC is told."""
    bag: str = ''
    """Where to record its bag (on the worker's host), '' for none."""
    record_failed: bool = False
    """Run a failed trial again with its bag recorded into ``bag``."""

    @property
    def key(self) -> str:
        return trial_key(self.config, self.wearer)


def trial_key(config: TrialConfig, wearer: int) -> str:
    """Return the hash of a trial's full configuration: its row's name in the table."""
    text = json.dumps({'version': KEY_VERSION, 'wearer': wearer, 'config': config.to_json()},
                      sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def arm_overrides(arm: ArmParams) -> dict[str, float]:
    """Return arm_plant's parameters that make its arm ``arm``."""
    return {name: float(getattr(arm, name)) for name in ARM_FIELDS}


def gc_told(arm: ArmParams, error: float) -> dict[str, float]:
    """Return agc_controller's parameters that tell GC ``arm``, m_e and l_c off by ``error``."""
    return {'gc.forearm_mass': arm.forearm_mass * (1.0 + error),
            'gc.com_distance': arm.com_distance * (1.0 + error),
            'gc.forearm_length': arm.forearm_length,
            'gc.wrist_distance': arm.wrist_distance}


def wearers_of(spec: StudySpec) -> list[Wearer | None]:
    """Return the study's wearers (``[None]``: the paper's arm alone)."""
    return list(sample_wearers(spec.wearers, spec.seed)) if spec.wearers else [None]


def _laws(spec: StudySpec) -> list[tuple[str, str, float]]:
    """
    Return the laws as (controller, estimator, GC's error), in the sweep's order.

    AGC once per estimator, GC once per error, unassisted once.
    """
    laws = []
    for controller in (c for c in MODES if c in spec.controllers):
        estimators = spec.estimators if controller == 'agc' else spec.estimators[:1]
        errors = spec.gc_errors if controller == 'gc' else spec.gc_errors[:1]
        laws += [(controller, e, g) for e in estimators for g in errors]
    return laws


def trials(spec: StudySpec, base: TrialConfig | None = None) -> list[StudyTrial]:
    """
    Return every trial of the study, in the table's order.

    Order: wearer, plant back end, sensor preset, seed, reference, payload, controller (the
    sweep's order), estimator or GC's error. A ``sample`` keeps that many of them, drawn with
    the spec's seed, in that order.

    ``base`` gives what the spec does not say: how each trial runs (deployment, namespace,
    executor, timing) and the payload GC is told (``gc_payload``, GC's trials only); the
    default is a study's, in-process. Unassisted and AGC trials take neither GC's error nor
    its payload: they do not depend on them (``results.condition``).
    """
    # What GC is told of a sampled wearer (0.19 s to make): not made for the paper's arm alone.
    average = average_arm() if spec.wearers else ArmParams()
    base = replace(TrialConfig(deployment='in-process') if base is None else base,
                   duration_s=spec.duration, rate_hz=spec.rate)
    out: list[StudyTrial] = []
    for wearer in wearers_of(spec):
        plant: dict[str, float] = {} if wearer is None else arm_overrides(wearer.arm)
        told_arm = ArmParams() if wearer is None else average
        who: dict[str, Any] = {} if wearer is None else {
            'sex': wearer.sex, 'stature_m': wearer.stature_m,
            'body_mass_kg': wearer.body_mass_kg,
            'sigma_distance': (wearer.arm.sigma - average.sigma) / average.sigma}
        for model, preset, seed, reference, payload, (controller, estimator, error) in (
                itertools.product(spec.plants, spec.sensors, spec.seeds, spec.references,
                                  spec.payloads, _laws(spec))):
            told = {} if wearer is None or controller != 'gc' else gc_told(told_arm, error)
            config = replace(
                base, controller=controller, payload_kg=float(payload), estimator=estimator,
                sensors=preset, seed=seed, reference=reference,
                gc_error=float(error) if controller == 'gc' else 0.0,
                gc_payload=base.gc_payload if controller == 'gc' else None,
                plant={**base.plant, **plant},
                controller_params={**base.controller_params, **told}, plant_model=model)
            out.append(StudyTrial(index=len(out), wearer=-1 if wearer is None else wearer.index,
                                  config=config, **who))
    if spec.sample and spec.sample < len(out):
        rng = np.random.Generator(np.random.PCG64(spec.seed))
        chosen = sorted(int(k) for k in rng.choice(len(out), size=spec.sample, replace=False))
        out = [replace(out[k], index=n) for n, k in enumerate(chosen)]
    return out
