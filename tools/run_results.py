#!/usr/bin/env python3
"""Run the trials behind the documented results and keep what they measured in docs/results/.

    .venv/bin/python tools/run_results.py            # ~3 min on two cores
    .venv/bin/python tools/generate_docs.py          # the tables, from these files

* ``docs/results/sweep.csv``: the paper's sweep (unassisted, GC and AGC with both estimators at
  0, 3, 5 and 10 kg; 4 s, 1 kHz, lockstep), ``exosuit-sweep``'s own summary table;
* ``docs/figures/``: the sweep's Fig. 7 and Fig. 8;
* ``docs/results/payload_step.json``: GC and AGC trials that pick up 7 kg and put 10 kg down
  mid-trial (``exosuit-trial --payload-step``), their summaries.

Every trial runs in this process (``--in-process``: the same figures as through the node
processes, to the last bit), its bags in a temporary directory. The tables in docs/ are
rendered from these files by ``tools/generate_docs.py``, and a test checks they agree.
"""

from __future__ import annotations

import json
from pathlib import Path
import shutil
import sys
import tempfile

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from exosuit_control.trials.config import TrialConfig  # noqa: E402
from exosuit_control.trials.live import run_trial  # noqa: E402
from exosuit_control.trials.results import write_results  # noqa: E402
from exosuit_control.trials.sweep import conditions, run_sweep  # noqa: E402

RESULTS = ROOT / 'docs' / 'results'
FIGURES = ROOT / 'docs' / 'figures'
PAYLOAD_STEPS = [('gc', 3.0, (1.5, 10.0)), ('gc', 10.0, (1.5, 0.0)),
                 ('agc', 3.0, (1.5, 10.0)), ('agc', 10.0, (1.5, 0.0))]


def main() -> int:
    RESULTS.mkdir(parents=True, exist_ok=True)
    FIGURES.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix='exosuit-results-') as tmp:
        out = Path(tmp) / 'sweep'
        configs = conditions((0.0, 3.0, 5.0, 10.0), ('none', 'gc', 'agc'),
                             ('least_squares', 'gradient'), TrialConfig(deployment='in-process'))
        trials = run_sweep(configs, out)
        write_results(out, trials)
        shutil.copyfile(out / 'summary.csv', RESULTS / 'sweep.csv')
        for figure in ('fig7_parameter_error.png', 'fig8_metabolic_reduction.png'):
            shutil.copyfile(out / figure, FIGURES / figure)
    steps = []
    for controller, payload, step in PAYLOAD_STEPS:
        print(f'payload step: {controller} {payload:g} -> {step[1]:g} kg at {step[0]:g} s',
              flush=True)
        summary = run_trial(TrialConfig(controller=controller, payload_kg=payload,
                                        payload_step=step, deployment='in-process'))
        steps.append(summary.to_json())
    (RESULTS / 'payload_step.json').write_text(json.dumps(steps, indent=1) + '\n')
    print(f'wrote {RESULTS.relative_to(ROOT)}/sweep.csv, payload_step.json and '
          f'{FIGURES.relative_to(ROOT)}/')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
