# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What the operator console costs the lockstep graph: steps/s without it, with it, with its page.

The page is open in headless Chromium; the three are measured back to back in each repeat.

    .venv/bin/python bench/console.py [--repeat 5] [--steps 8000] [--json PATH]

Each repeat runs the same AGC trial at 3 kg (``separate`` deployment) three ways, in an order
that rotates from one repeat to the next so that a change of load on the machine does not
favour one: ``plain`` (no console), ``console`` (``exosuit-trial --console``: the console
process, nice 5, nobody watching) and ``console + page`` (the same, with the page open in
Debian's headless Chromium, which starts and loads the page before the trial starts). Prints
the median steps/s of each with [min–max], and the within-repeat ratios to ``plain``; over the
stepping window, the page's WebSocket frames and plot updates per second and the CPU (% of one
core, from /proc) of the console process and of all of Chromium's processes. The target
(issue 13): the page open costs at most 10 % steps/s, with >= 20 plot updates/s.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import contextlib
import json
import os
from pathlib import Path
import platform
import shutil
import statistics
import sys
import tempfile
import time
from typing import Any

from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.live import LiveTrial
from exosuit_control.trials.procstat import cpu_seconds
from exosuit_control.trials.summary import summarise

CHROMIUM_FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                  '--no-first-run', '--disable-background-networking',
                  '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage',
                  '--window-size=1500,1250')
WAYS = ('plain', 'console', 'console + page')


@contextlib.contextmanager
def page(url: str, nice: str | None = None) -> Any:
    """
    Open the console's page in headless Chromium and yield it live (it has drawn a frame).

    With ``nice`` N, Chromium and all its processes run that much nicer (``nice -n N``); with
    ``nice`` 'idle', at the idle scheduling policy (``chrt --idle 0``: any other runnable
    process on the core goes first).
    """
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix='exosuit-bench-chromium-')
    options = webdriver.ChromeOptions()
    options.binary_location = '/usr/bin/chromium'
    if nice is not None:  # a wrapper: the browser's processes inherit its priority
        wrapper = Path(profile) / 'chromium-niced'
        lower = 'chrt --idle 0' if nice == 'idle' else f'nice -n {int(nice)}'
        wrapper.write_text(f'#!/bin/sh\nexec {lower} /usr/bin/chromium "$@"\n')
        wrapper.chmod(0o700)
        options.binary_location = str(wrapper)
    for flag in (*CHROMIUM_FLAGS, f'--user-data-dir={profile}'):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(executable_path='/usr/bin/chromedriver'),
                              options=options)
    try:
        driver.get(url)
        deadline = time.monotonic() + 60
        while not driver.execute_script('return (window.consoleStats || {}).frames'):
            if time.monotonic() > deadline:
                raise RuntimeError('the page never drew a frame')
            time.sleep(0.1)
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def process_tree(pid: int) -> list[int]:
    """Return ``pid`` and all its descendants now (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                text = (entry / 'stat').read_text()
            except OSError:
                continue
            parent = int(text[text.rindex(')') + 2:].split()[1])
            children.setdefault(parent, []).append(int(entry.name))
    found, todo = [], [pid]
    while todo:
        found.append(todo.pop())
        todo += children.get(found[-1], [])
    return found


def page_stats(driver: Any) -> tuple[int, int]:
    """(WebSocket frames received, plot updates drawn) so far, as the page counts them."""
    stats = driver.execute_script('return window.consoleStats')
    return int(stats['frames']), int(stats['plots'])


def trial(way: str, steps: int) -> dict[str, Any]:
    """One trial ``way``: plain, console, or console + page [at plot_rate N]."""
    config = TrialConfig(controller='agc', payload_kg=3.0, duration_s=steps / 1000.0)
    console = None if way == 'plain' else {'port': 0}
    with LiveTrial(config, console=console) as live:
        url = live.console_url or ''
        if 'plot_rate' in way:
            url += f'&plot_rate={way.split()[-1]}'
        nice = way.split()[-1] if 'Chromium nice' in way or 'Chromium idle' in way else None
        with (page(url, nice) if way.startswith('console + page') and url
              else contextlib.nullcontext()) as driver:
            # Chromium's processes (browser, renderer, GPU, utility) with the page loaded.
            chromium = [] if driver is None else process_tree(driver.service.process.pid)
            live.start()  # the loop steps from here on (live.process_stats: the same window)
            before = page_stats(driver) if driver is not None else (0, 0)
            cpu = sum(cpu_seconds(pid) for pid in chromium)
            began = time.monotonic()
            live.wait_finished()
            wall = time.monotonic() - began
            cpu = sum(cpu_seconds(pid) for pid in chromium) - cpu
            after = page_stats(driver) if driver is not None else (0, 0)
        summary = summarise(config, live.recording)
        stats = {name: {'cpu_pct': usage.cpu_pct} for name, usage in live.process_stats.items()}
        if driver is not None:
            stats['chromium'] = {'cpu_pct': 100.0 * cpu / wall}
        live.stop()
    page_rates = ((after[0] - before[0]) / wall, (after[1] - before[1]) / wall) \
        if driver is not None else (None, None)
    return {'steps_per_s': summary.lockstep_steps_per_s, 'missed': summary.missed_commands,
            'page_frames_per_s': page_rates[0], 'page_plots_per_s': page_rates[1],
            'processes': stats}


def spread(values: list[float]) -> str:
    return f'{statistics.median(values):.0f} [{min(values):.0f}–{max(values):.0f}]'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=5)
    parser.add_argument('--steps', type=int, default=8000)
    parser.add_argument('--json', type=Path, metavar='PATH')
    parser.add_argument('--plot-rates', default='', metavar='N,...',
                        help='also with the page at these plot rates (?plot_rate=N; the '
                        "page's default is 20)")
    parser.add_argument('--chromium-nice', default='', metavar='N,...',
                        help='also with the page in a Chromium run at these nice levels '
                        "('idle': the idle scheduling policy)")
    args = parser.parse_args(argv)
    ways = [*WAYS, *(f'console + page, plot_rate {n}' for n in args.plot_rates.split(',') if n),
            *(f'console + page, Chromium {"idle" if n == "idle" else "nice " + n}'
              for n in args.chromium_nice.split(',') if n)]
    load_start = os.getloadavg()[0]
    began = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
    runs: dict[str, list[dict[str, Any]]] = {way: [] for way in ways}
    for r in range(args.repeat):
        order = ways[r % len(ways):] + ways[:r % len(ways)]
        for way in order:
            result = trial(way, args.steps)
            runs[way].append(result)
            frames, plots = result['page_frames_per_s'], result['page_plots_per_s']
            cpu = {name: p['cpu_pct'] for name, p in result['processes'].items()}
            note = '' if 'exosuit_console' not in cpu else \
                f'  console {cpu["exosuit_console"]:.0f} % of a core'
            if frames is not None:
                note += (f', Chromium {cpu["chromium"]:.0f} %; the page got {frames:.1f} '
                         f'frames/s, drew {plots:.1f} plot updates/s')
            print(f'repeat {r + 1}: {way:32} {result["steps_per_s"]:7.0f} steps/s{note}',
                  flush=True)
    load_end = os.getloadavg()[0]
    print(f'\n{began}, {os.cpu_count()} cores, Python {platform.python_version()}; load '
          f'average {load_start:.1f} at the start, {load_end:.1f} at the end; '
          f'{args.repeat} repeats of {args.steps} steps (AGC at 3 kg, separate processes)\n')
    print('| graph | steps/s | ratio to plain (within a repeat) | console CPU % | Chromium CPU % '
          '| plot updates/s |')
    print('|---|---|---|---|---|---|')
    plain = [run['steps_per_s'] for run in runs['plain']]

    def column(of: list[dict[str, Any]], pick: Callable[[dict[str, Any]], Any]) -> str:
        got = [v for v in map(pick, of) if v is not None]
        return spread(got) if got else '–'
    for way in ways:
        values = [run['steps_per_s'] for run in runs[way]]
        ratios = [v / p for v, p in zip(values, plain)]
        console = column(runs[way], lambda r: r['processes'].get('exosuit_console', {}).get(
            'cpu_pct'))
        chromium = column(runs[way], lambda r: r['processes'].get('chromium', {}).get('cpu_pct'))
        plots = column(runs[way], lambda r: r['page_plots_per_s'])
        print(f'| {way} | {spread(values)} | {statistics.median(ratios):.3f} '
              f'[{min(ratios):.3f}–{max(ratios):.3f}] | {console} | {chromium} | {plots} |')
    if args.json:
        args.json.write_text(json.dumps({'measured': began, 'load': [load_start, load_end],
                                         'steps': args.steps, 'runs': runs}, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
