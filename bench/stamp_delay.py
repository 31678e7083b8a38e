# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Real-time stamps against the clock over a long run: prints the figures.

What `ros2 topic delay /joint_states` shows, measured without its own lag.

    .venv/bin/python bench/stamp_delay.py [--seconds 300] [--rate 1000] [--json PATH]

The plant, the controller (GC) and the cable drive run in real time, each in its own process
(as `ros2 run` starts them). A watcher in this process takes every /joint_states sample raw and
pairs its header stamp with the time the middleware received it (``received_timestamp`` of the
message info, set on arrival by Fast DDS's own thread, so a Python side that falls behind does
not count). The delay is receipt − stamp: near zero and flat if each sample is stamped with
the plant's clock at its tick; growing if stamps were counted from the start (``t0 + k·dt``)
while the timer skips ticks. ``drift`` is the median delay of the last tenth of the run minus
that of the first tenth. The plant's own counts (``skipped_ticks``, ``missed_commands``,
on-time share) come from its diagnostics.

``measure`` is what test/test_realtime.py runs for a short while; nothing here asserts.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
from pathlib import Path
import statistics
import sys
import time
from typing import Any

from exosuit_control.trials.config import node_parameters, TrialConfig
from exosuit_control.trials.graph import isolated_domain, NodeGraph
from exosuit_control.trials.live import ros_context, set_parameters

NODES = ('arm_plant', 'agc_controller', 'cable_transmission')


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float('nan')


def delay_figures(pairs: list[tuple[int, int]]) -> dict[str, float]:
    """Figures of (stamp ns, received ns) pairs, in the order received: delays in ms."""
    delays = sorted((received - stamp) * 1e-6 for stamp, received in pairs)
    tenth = max(1, len(pairs) // 10)
    first = [(r - s) * 1e-6 for s, r in pairs[:tenth]]
    last = [(r - s) * 1e-6 for s, r in pairs[-tenth:]]
    return {
        'samples': len(pairs),
        'span_s': (pairs[-1][0] - pairs[0][0]) * 1e-9 if pairs else 0.0,
        'delay_median_ms': _median(delays),
        'delay_p99_ms': delays[min(len(delays) - 1, int(0.99 * len(delays)))] if delays
        else float('nan'),
        'delay_max_ms': delays[-1] if delays else float('nan'),
        'delay_first_tenth_ms': _median(first),
        'delay_last_tenth_ms': _median(last),
        'drift_ms': _median(last) - _median(first),
    }


def measure(seconds: float, rate_hz: float = 1000.0) -> dict[str, Any]:
    """Run the real-time loop until ``seconds`` of stamps have been received; the figures."""
    from diagnostic_msgs.msg import DiagnosticArray
    from exosuit_control.ros import qos
    from exosuit_control.ros.nodes.runner import make_executor
    from exosuit_control.ros.wire import cdr_stamp
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState

    realtime = {'timing': 'realtime'}
    config = TrialConfig(controller='gc', payload_kg=3.0, duration_s=1.0, rate_hz=rate_hz,
                         # unlimited steps; controller, cable and this watcher read the samples
                         plant={**realtime, 'duration': 0.0, 'min_subscribers': 3},
                         controller_params=realtime, cable=realtime)
    parameters = node_parameters(config)
    pairs: list[tuple[int, int]] = []
    plant: dict[str, str] = {}
    reported = [-1]
    """The plant's newest report's stamp (ns; in real time its clock, the samples' clock)."""
    with isolated_domain() as domain, NodeGraph(domain) as graph:
        for name in NODES:
            graph.start(name, parameters[name])
        with ros_context(domain) as context:
            watcher = Node('stamp_delay_watcher', context=context)

            def on_sample(data: bytes, info: dict[str, int]) -> None:
                stamp = cdr_stamp(data)
                if stamp is not None:
                    pairs.append((stamp, info['received_timestamp']))

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    if status.name == 'arm_plant':
                        plant.clear()
                        plant.update((kv.key, kv.value) for kv in status.values)
                        reported[0] = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec

            watcher.create_subscription(JointState, '/joint_states', on_sample, qos.OBSERVE,
                                        raw=True)
            watcher.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics,
                                        qos.COMMAND)
            spinner = make_executor('single', context)  # events: no message info
            spinner.add_node(watcher)
            deadline = time.monotonic() + 120.0 + 3.0 * seconds

            def spin_until(condition: Callable[[], bool], what: str) -> None:
                graph.spin_until(spinner, condition, what, deadline)

            client = AsyncParameterClient(watcher, 'arm_plant')
            spin_until(client.services_are_ready, 'the plant')
            set_parameters(client, [Parameter('autostart', value=True)], spin_until,
                           'autostart')
            spin_until(lambda: len(pairs) > 1 and pairs[-1][0] - pairs[0][0] >= seconds * 1e9,
                       f'{seconds:g} s of samples')
            # The samples taken, and the plant's counts from a report made after the last
            # of them (not merely received after it: one made before may come later).
            taken = list(pairs)
            spin_until(lambda: reported[0] >= taken[-1][0],
                       "the plant's report of its last sample")
            spinner.shutdown()
        graph.stop()
    figures: dict[str, Any] = delay_figures(taken)
    figures['rate_hz'] = rate_hz
    figures['plant'] = {k: plant[k] for k in ('step', 'skipped_ticks', 'missed_commands')
                        if k in plant}
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=300.0)
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--json', type=Path)
    args = parser.parse_args(argv)
    figures = measure(args.seconds, args.rate)
    for key, value in figures.items():
        print(f'{key:>22}: {value:.4g}' if isinstance(value, float) else f'{key:>22}: {value}')
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
