# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Two hosts over DDS: the plant on one, controller + cable drive on the other, in real time.

The hosts are two network namespaces joined by a veth pair, each with nothing but its loopback
and its end of the pair, so no DDS packet can leave them. Discovery stays off multicast
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and reaches the other host by unicast
(``ROS_STATIC_PEERS``): what docs/usage.md tells a user to do on a real network. Needs root
(``ip netns``), which CI has.
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
import os
from pathlib import Path
import select
import subprocess
import sys
import time

from exosuit_control.trials.graph import executable, isolated_domain, NodeGraph, parameter_args
import pytest

RATE_HZ = 200.0
HERE = Path(__file__).resolve().parent


def ip(*args: str) -> None:
    subprocess.run(['ip', *args], check=True, capture_output=True, text=True)


@contextlib.contextmanager
def two_hosts() -> Iterator[tuple[str, str, str]]:
    """Namespaces (plant host, suit host) joined by a veth; the plant host's end's name."""
    tag = f'{os.getpid() % 100000}'
    hosts, link = (f'exo{tag}p', f'exo{tag}s'), f've{tag}p'
    subnet = f'10.{200 + os.getpid() % 50}.{os.getpid() % 250}'
    try:
        for host in hosts:
            ip('netns', 'add', host)
        ip('link', 'add', link, 'type', 'veth', 'peer', 'name', f've{tag}s')
        for host, end, address in zip(hosts, (link, f've{tag}s'), ('1', '2')):
            ip('link', 'set', end, 'netns', host)
            ip('-n', host, 'addr', 'add', f'{subnet}.{address}/24', 'dev', end)
            ip('-n', host, 'link', 'set', end, 'up')
            ip('-n', host, 'link', 'set', 'lo', 'up')
    except (subprocess.CalledProcessError, FileNotFoundError) as exc:
        pytest.fail(f'cannot make network namespaces (needs root and iproute2): {exc}')
    try:
        yield hosts[0], hosts[1], link
    finally:
        for host in hosts:  # deleting a namespace deletes its end of the pair, and the pair
            subprocess.run(['ip', 'netns', 'del', host], capture_output=True)


def on_host(host: str, peer: str, cmd: list[str]) -> list[str]:
    return ['ip', 'netns', 'exec', host, 'env', f'ROS_STATIC_PEERS={peer}', *cmd]


class Samples:
    """The probe's lines: (stamp ns, motor torque) per sample, read as they come."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self.proc, self.rows, self._tail = proc, [], b''

    def read(self, timeout: float = 0.1) -> None:
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            return
        data = os.read(self.proc.stdout.fileno(), 1 << 16)
        assert data, f'the probe ended: {self.proc.poll()}'
        lines = (self._tail + data).split(b'\n')
        self._tail = lines.pop()
        self.rows += [(int(a), float(b)) for a, b in (line.split() for line in lines)]

    def until(self, condition, graph: NodeGraph, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            graph.check_alive()
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            self.read()


def test_the_loop_closes_across_two_hosts_and_a_cut_link_ends_in_zero_torque(tmp_path):
    with two_hosts() as (plant_host, suit_host, plant_end), isolated_domain() as domain, \
            NodeGraph(domain, workdir=tmp_path) as graph:
        ns_ip = {}
        for host in (plant_host, suit_host):
            out = subprocess.run(['ip', '-n', host, '-o', '-4', 'addr', 'show'], check=True,
                                 capture_output=True, text=True).stdout
            ns_ip[host] = next(line.split()[3].split('/')[0] for line in out.splitlines()
                               if ' lo ' not in line)
            links = subprocess.run(['ip', '-n', host, '-o', 'link'], check=True,
                                   capture_output=True, text=True).stdout.splitlines()
            assert len(links) == 2  # lo and its end of the pair: nothing else to leave by
        realtime = {'timing': 'realtime', 'rate_hz': RATE_HZ}
        plant = {**realtime, 'payload_mass': 3.0, 'duration': 0.0, 'min_subscribers': 2}
        suit = {'agc_controller': {**realtime, 'mode': 'gc', 'gc.payload_mass': 3.0},
                'cable_transmission': dict(realtime)}
        env = graph.env
        cmd = [*executable('arm_plant', env), '--ros-args',
               *parameter_args('arm_plant', plant, tmp_path, env)]
        graph.start_command('arm_plant', on_host(plant_host, ns_ip[suit_host], cmd))
        cmd = [*executable('exosuit_suit', env), '--nodes', ','.join(suit), '--ros-args']
        for name, parameters in suit.items():
            cmd += parameter_args(name, parameters, tmp_path, env)
        graph.start_command('suit', on_host(suit_host, ns_ip[plant_host], cmd))
        probe = subprocess.Popen(
            on_host(plant_host, ns_ip[suit_host], [sys.executable, str(HERE / 'hostprobe.py')]),
            env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        try:
            samples = Samples(probe)
            samples.until(lambda: any(t > 0.0 for _, t in samples.rows[-20:]), graph, 90.0,
                          'torque at the motor: the loop closed across the link')
            # Cut the link: no command can reach the motor side any more.
            ip('-n', plant_host, 'link', 'set', plant_end, 'down')
            cut = time.time_ns()
            after = len(samples.rows)
            samples.until(lambda: len(samples.rows) - after >= RATE_HZ, graph, 60.0,
                          'a second of samples with the link cut')
            # Each tick without a fresh command runs with zero (the motor side's own rule);
            # what arrived before the cut is gone within its one tick.
            late = [(s, t) for s, t in samples.rows[after:] if s > cut + 100_000_000]
            assert late and all(t == 0.0 for _, t in late), late[:5]
            graph.check_alive()
            # Restore it: assistance resumes, nothing was restarted.
            ip('-n', plant_host, 'link', 'set', plant_end, 'up')
            restored = len(samples.rows)
            samples.until(lambda: any(t > 0.0 for _, t in samples.rows[restored:]), graph,
                          90.0, 'torque again once the link is back')
            graph.check_alive()
        finally:
            probe.terminate()
            probe.wait(timeout=30)
