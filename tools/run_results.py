#!/usr/bin/env python3
"""Run the trials behind the documented results and keep what they measured in docs/results/.

    .venv/bin/python tools/run_results.py            # ~8 min on two cores
    .venv/bin/python tools/run_results.py --only sensors
    .venv/bin/python tools/generate_docs.py          # the tables, from these files

* ``docs/results/sweep.csv``: the paper's sweep (unassisted, GC and AGC with both estimators at
  0, 3, 5 and 10 kg; 4 s, 1 kHz, lockstep), ``exosuit-sweep``'s own summary table;
* ``docs/figures/``: the sweep's Fig. 7 and Fig. 8;
* ``docs/results/payload_step.json``: GC and AGC trials that pick up 7 kg and put 10 kg down
  mid-trial (``exosuit-trial --payload-step``), their summaries;
* ``docs/results/sensors.json``: the suit's measured signals (``--sensors``) and a GC told the
  wrong arm (``--gc-error 0.2 --gc-payload 0``) against AGC with each estimator, at 3 and 10 kg:
  each trial's summary, or why it could not be summarised.

Every trial runs in this process (``--in-process``: the same figures as through the node
processes, to the last bit), its bags in a temporary directory. The tables in docs/ are
rendered from these files by ``tools/generate_docs.py``, and a test checks they agree.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import shutil
import sys
import tempfile

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from exosuit_control.trials.config import TrialConfig, TrialError  # noqa: E402
from exosuit_control.trials.live import run_trial  # noqa: E402
from exosuit_control.trials.results import write_results  # noqa: E402
from exosuit_control.trials.sweep import conditions, run_sweep  # noqa: E402

RESULTS = ROOT / 'docs' / 'results'
FIGURES = ROOT / 'docs' / 'figures'
SENSOR_STUDY = [  # (label, TrialConfig fields)
    ('unassisted', {'controller': 'none'}),
    ('GC', {'controller': 'gc'}),
    ('GC told wrong', {'controller': 'gc', 'gc_error': 0.2, 'gc_payload': 0.0}),
    ('AGC filtered', {'controller': 'agc', 'estimator': 'filtered'}),
    ('AGC least_squares', {'controller': 'agc', 'estimator': 'least_squares'}),
    ('AGC gradient', {'controller': 'agc', 'estimator': 'gradient'}),
]
PAYLOAD_STEPS = [('gc', 3.0, (1.5, 10.0)), ('gc', 10.0, (1.5, 0.0)),
                 ('agc', 3.0, (1.5, 10.0)), ('agc', 10.0, (1.5, 0.0))]


def sweep() -> None:
    """The paper's sweep: docs/results/sweep.csv and its two figures."""
    with tempfile.TemporaryDirectory(prefix='exosuit-results-') as tmp:
        out = Path(tmp) / 'sweep'
        configs = conditions((0.0, 3.0, 5.0, 10.0), ('none', 'gc', 'agc'),
                             ('least_squares', 'gradient'), TrialConfig(deployment='in-process'))
        trials = run_sweep(configs, out)
        write_results(out, trials)
        shutil.copyfile(out / 'summary.csv', RESULTS / 'sweep.csv')
        for figure in ('fig7_parameter_error.png', 'fig8_metabolic_reduction.png'):
            shutil.copyfile(out / figure, FIGURES / figure)


def payload_steps() -> None:
    """docs/results/payload_step.json."""
    steps = []
    for controller, payload, step in PAYLOAD_STEPS:
        print(f'payload step: {controller} {payload:g} -> {step[1]:g} kg at {step[0]:g} s',
              flush=True)
        summary = run_trial(TrialConfig(controller=controller, payload_kg=payload,
                                        payload_step=step, deployment='in-process'))
        steps.append(summary.to_json())
    (RESULTS / 'payload_step.json').write_text(json.dumps(steps, indent=1) + '\n')


def sensor_study() -> None:
    """docs/results/sensors.json."""
    study = []
    for payload in (3.0, 10.0):
        for sensors in ('ideal', 'realistic', 'harsh'):
            for label, fields in SENSOR_STUDY:
                print(f'sensors: {label} at {payload:g} kg, {sensors}', flush=True)
                row: dict[str, object] = {'label': label, 'payload_kg': payload,
                                          'sensors': sensors}
                try:
                    row['summary'] = run_trial(TrialConfig(
                        payload_kg=payload, sensors=sensors, deployment='in-process',
                        **fields)).to_json()  # type: ignore[arg-type]
                except TrialError as exc:  # e.g. the arm flung beyond what the monitor reads
                    row['failed'] = str(exc)
                study.append(row)
    (RESULTS / 'sensors.json').write_text(json.dumps(study, indent=1) + '\n')


PARTS = {'sweep': sweep, 'payload-step': payload_steps, 'sensors': sensor_study}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--only', nargs='+', choices=PARTS, default=list(PARTS),
                        help='measure only these (default: all)')
    args = parser.parse_args(argv)
    RESULTS.mkdir(parents=True, exist_ok=True)
    FIGURES.mkdir(parents=True, exist_ok=True)
    for part in args.only:
        PARTS[part]()
    print(f'wrote into {RESULTS.relative_to(ROOT)}/ and {FIGURES.relative_to(ROOT)}/')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
