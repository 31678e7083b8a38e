# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The README's example output is what the code prints for that trial.

It is rendered (tools/generate_docs.py, checked by test_lint) from a real run kept in
docs/results/readme_example.json (tools/run_results.py --only readme): the default sweep's AGC
trial at 3 kg. Here the same trial runs again, in this process (the same figures as through the
node processes, to the last bit), and every figure the README prints of it that does not depend
on the machine (wall time, steps per second, the bag's size) must be the one kept.
"""

from __future__ import annotations

from dataclasses import replace
import json
from pathlib import Path
import re

from exosuit_control.trials.cli import format_progress, format_swept, format_trial
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.live import run_trial
from exosuit_control.trials.summary import BagInfo, TrialSummary
from exosuit_control.trials.sweep import conditions, DEFAULT_PAYLOADS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = json.loads((ROOT / 'docs' / 'results' / 'readme_example.json').read_text())
MACHINE = re.compile(r'  \d+ steps/s$')
"""What format_trial prints that depends on the machine."""


def test_the_readme_shows_the_sweep_trial_it_names():
    config = TrialConfig.from_json(EXAMPLE['config'])
    configs = conditions(DEFAULT_PAYLOADS, ('none', 'gc', 'agc'), ('least_squares',),
                         TrialConfig())
    assert configs[EXAMPLE['sweep_index'] - 1] == config
    assert EXAMPLE['sweep_trials'] == len(configs)
    readme = (ROOT / 'README.md').read_text()
    assert format_progress(EXAMPLE['sweep_index'], len(configs), config) in readme


def test_the_readme_example_trial_prints_what_it_shows():
    config = TrialConfig.from_json(EXAMPLE['config'])
    kept = TrialSummary.from_json(EXAMPLE['summary'])
    summary = run_trial(replace(config, deployment='in-process'))
    now, then = format_trial(summary), format_trial(kept)
    assert MACHINE.search(now) and MACHINE.search(then)
    assert MACHINE.sub('', now) == MACHINE.sub('', then)
    # The sweep's line: this run's figures, the kept run's bag and wall time.
    swept = format_swept(summary, BagInfo(**EXAMPLE['bag']), EXAMPLE['seconds'])
    assert swept in (ROOT / 'README.md').read_text()
