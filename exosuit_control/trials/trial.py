"""exosuit-trial: run a paper trial through the real node graph and summarise it.

The four nodes start as separate processes (the way ``ros2 run`` starts them) on a ROS domain
of their own with discovery kept on this host; the trial runs in lockstep, then every process is
stopped, also on Ctrl-C or an error. ``--deployment`` groups nodes into shared processes
(``exosuit_suit``), ``--in-process`` runs them all inside the trial's own process; lockstep
makes every figure the same whatever the deployment.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator, Sequence
import contextlib
from dataclasses import asdict, dataclass, field
import json
import math
import os
from pathlib import Path
import sys
import time
from typing import Any, TYPE_CHECKING, TypeVar

from exosuit_control.control.controllers import MODES
from exosuit_control.control.estimators import ESTIMATOR_KINDS
from exosuit_control.ros import interrupts
from exosuit_control.trials.bags import read_metadata, STORAGES
from exosuit_control.trials.deployment import IN_PROCESS, NAMED, NODES, parse_deployment
from exosuit_control.trials.graph import (
    isolated_domain,
    NodeGraph,
    parameter_args,
    ros_environment,
)
from exosuit_control.trials.metrics import (
    convergence_time,
    peak,
    reduction_percent,
    relative_error,
    rms,
)
from exosuit_control.trials.procstat import CpuWindow
from exosuit_control.trials.recording import (
    RECORDER_METADATA_KEY,
    Recording,
    TRIAL_METADATA_KEY,
    TRIAL_TOPICS,
)
from exosuit_sim.arm import ArmParams
from exosuit_sim.energy import ENERGY_NAMES
from exosuit_sim.reference import REFERENCE_KINDS

if TYPE_CHECKING:
    from rclpy.context import Context

PAPER_TABLE_5 = {0.0: (35.0, 28.0), 3.0: (65.0, 50.0), 5.0: (67.0, 66.0), 10.0: (67.0, 66.0)}
"""The paper's Table 5: % reduction of RMS human torque, (GC, AGC), by payload (kg)."""
PAPER_FIG_8_HIGH_PAYLOAD = (67.0, 63.0)
"""The paper's Fig. 8: % metabolic reduction GC, AGC, where it levels off at high payloads."""


@dataclass(frozen=True)
class TrialConfig:
    controller: str = 'agc'
    payload_kg: float = 0.0
    duration_s: float = 4.0
    rate_hz: float = 1000.0
    reference: str = 'flex'
    estimator: str = 'least_squares'
    gravity_feedforward: str = 'auto'
    """``auto``: the human carries gravity only when unassisted; ``on``/``off`` force it."""
    executor: str = 'events'
    deployment: str = 'separate'
    """Which nodes share a process (``exosuit_control.trials.deployment``); ``in-process`` runs
    every node inside the trial's own process, on the observer's executor."""
    plant: dict[str, Any] = field(default_factory=dict)
    controller_params: dict[str, Any] = field(default_factory=dict)
    cable: dict[str, Any] = field(default_factory=dict)
    monitor: dict[str, Any] = field(default_factory=dict)
    timeout_s: float = 0.0
    """Give up after this wall time (0: 60 s + 30 × duration)."""
    payload_step: tuple[float, float] | None = None
    """(time s, kg): the payload changes then; GC is told, AGC is not."""

    @property
    def human_gravity(self) -> bool:
        if self.gravity_feedforward == 'auto':
            return self.controller == 'none'
        return self.gravity_feedforward == 'on'

    @property
    def dt_ns(self) -> int:
        return round(1e9 / self.rate_hz)

    @property
    def steps(self) -> int:
        return round(self.duration_s * 1e9 / self.dt_ns)


def node_parameters(config: TrialConfig, recorder: bool = False) -> dict[str, dict[str, Any]]:
    """Parameters of each node for a trial; explicit overrides win.

    The plant waits for its /joint_states readers: controller, cable, monitor, the trial's
    observer and, when the trial is recorded, the recorder.
    """
    step: dict[str, dict[str, Any]] = {'arm_plant': {}, 'agc_controller': {}}
    if config.payload_step is not None:
        at, mass = float(config.payload_step[0]), float(config.payload_step[1])
        step = {'arm_plant': {'payload_step_time': at, 'payload_step_mass': mass},
                'agc_controller': {'gc.payload_step_time': at, 'gc.payload_step_mass': mass}}
    return {
        'arm_plant': {
            'timing': 'lockstep', 'rate_hz': float(config.rate_hz),
            'duration': float(config.duration_s), 'autostart': False,
            'min_subscribers': 5 if recorder else 4,
            # Lockstep: a command that takes long on a loaded machine is late, not missing.
            'command_timeout': 5.0,
            'payload_mass': float(config.payload_kg), 'reference.kind': config.reference,
            'human.gravity_feedforward': config.human_gravity, **step['arm_plant'],
            **config.plant},
        'agc_controller': {
            'mode': config.controller, 'rate_hz': float(config.rate_hz),
            'estimator.kind': config.estimator, 'gc.payload_mass': float(config.payload_kg),
            **step['agc_controller'], **config.controller_params},
        'cable_transmission': dict(config.cable),
        'metabolic_monitor': {'publish_rate_hz': 0.0, **config.monitor},
    }


class TrialError(RuntimeError):
    pass


RECORDED_STREAMS = (*TRIAL_TOPICS, '/clock')
"""Topics whose newest stamp tells that the recorder has the trial's last sample."""


@dataclass
class TrialResult:
    summary: dict[str, Any]
    recording: Recording
    bag: dict[str, Any] | None = None
    """With a bag: its path, storage, message count, size and the recorder's loss check."""


class LiveTrial:
    """One trial's graph, observer and (with ``bag``) recorder, stopped whatever happens.

    ``start`` waits for the graph (and the recorder) to connect and starts the plant,
    ``wait_finished`` for the last sample, ``wait_recorded`` for the recorder to hold what the
    nodes report publishing, ``stop`` stops every process (SIGINT first: the recorder closes
    its bag). ``run_trial`` does all four; tests use the steps to act in between.
    """

    def __init__(self, config: TrialConfig, bag: Path | str | None = None,
                 storage: str = 'mcap') -> None:
        self.config = config
        self.bag_path = Path(bag) if bag is not None else None
        self.storage = storage
        self.timeout = config.timeout_s or 60.0 + 30.0 * config.duration_s
        self.final_stamp = config.steps * config.dt_ns
        self._stack = contextlib.ExitStack()
        self.in_process = config.deployment == IN_PROCESS
        self.processes = () if self.in_process else parse_deployment(config.deployment)
        self.nodes: list[Any] = []
        """The graph's nodes when they run in this process (``in-process``)."""
        self.pids: dict[str, int] = {}
        self.process_stats: dict[str, dict[str, float]] = {}
        """CPU % and peak RSS of each node process over the stepping loop (``procstat``)."""
        self._usage: CpuWindow | None = None
        self.codes: dict[str, int | None] = {}
        self.may_exit: set[str] = set()
        """Processes whose exit does not end the trial (a test that kills the recorder)."""

    def __enter__(self) -> LiveTrial:
        # Imported here so that `exosuit-trial --help` does not pay for rclpy.
        from rclpy.task import Future

        from exosuit_control.ros.nodes.observer import TrialObserver
        from exosuit_control.ros.nodes.runner import make_executor
        from exosuit_control.ros.nodes.suit import make_nodes

        stack = self._stack
        try:
            domain = stack.enter_context(isolated_domain())
            self.graph = stack.enter_context(NodeGraph(
                domain, extra_args=['--executor', self.config.executor]))
            if self.bag_path is not None:
                if self.bag_path.exists():
                    raise TrialError(f'{self.bag_path} exists; a bag is never overwritten')
                self.graph.start('trial_recorder', recorder_parameters(
                    self.config, self.bag_path, self.storage))
            parameters = node_parameters(self.config, recorder=self.bag_path is not None)
            for group in self.processes:
                self.graph.start_group({name: parameters[name] for name in group})
            self.context = stack.enter_context(ros_context(domain))
            stack.callback(self._destroy_nodes)
            for name in (NODES if self.in_process else ()):
                # The same parameter files a node process would get.
                self.nodes += make_nodes([name], context=self.context, cli_args=[
                    '--ros-args', *parameter_args(name, parameters[name], self.graph.workdir)])
            self.observer = TrialObserver(context=self.context)
            self.executor = make_executor(self.config.executor, self.context)
            for node in (*self.nodes, self.observer):
                self.executor.add_node(node)
            self._idle = Future()  # never done: spin_until_future_complete runs its timeout
            self.pids = ({IN_PROCESS: os.getpid()} if self.in_process
                         else {p.name: p.pid for p in self.graph.processes})
            self.deadline = time.monotonic() + self.timeout
        except BaseException:
            stack.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def _destroy_nodes(self) -> None:
        for node in self.nodes:
            node.destroy_node()
        self.nodes = []

    @property
    def recording(self) -> Recording:
        return self.observer.recording

    def status(self, node: str) -> dict[str, str]:
        return self.recording.diagnostics.get(node, {})

    def spin_until(self, condition: Any, what: str, timeout: float | None = None) -> None:
        deadline = self.deadline if timeout is None else time.monotonic() + timeout
        next_check = 0.0
        while not condition():
            now = time.monotonic()
            if now >= next_check:  # waitpid on every process: not on every event
                next_check = now + 0.1
                for proc in self.graph.processes:
                    if not proc.alive() and proc.name not in self.may_exit:
                        raise TrialError(f'{proc.name} exited with status '
                                         f'{proc.popen.returncode}:\n{proc.log_tail()}')
            if now > deadline:
                raise TrialError(f'timed out waiting for {what}')
            # 10 ms at a time, not one event: in-process the executor runs every node's
            # callbacks in between without coming back here.
            with interrupts.deferred():
                self.executor.spin_until_future_complete(self._idle, timeout_sec=0.01)

    def start(self) -> None:
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        self.spin_until(self.observer.connected, 'the graph to connect')
        if self.bag_path is not None:
            self.spin_until(lambda: self.status('trial_recorder').get('ready') == 'true',
                            'the recorder to connect')
        client = AsyncParameterClient(self.observer, 'arm_plant')
        self.spin_until(lambda: client.services_are_ready(), 'arm_plant parameter services')
        result = set_parameters(client, [Parameter('autostart', value=True)], self.spin_until,
                                'arm_plant to accept autostart')
        if result is None or not result.results[0].successful:
            raise TrialError(f'arm_plant refused to start: {result}')
        self._usage = CpuWindow(self.pids)
        self._usage.start()

    def wait_finished(self) -> None:
        rec, final = self.recording, self.final_stamp

        def finished() -> bool:
            # Each stream is reliable and in order: its last sample means all of them.
            return (self.status('arm_plant').get('finished') == 'true' and final in rec.joints
                    and final in rec.human_torque and final in rec.reference
                    and final in rec.estimates and final in rec.energy)

        self.spin_until(finished, f'the trial to finish ({self.config.steps} steps)')
        if self._usage is not None:
            self.process_stats = self._usage.stop()  # while the processes still run

    def recorded(self) -> bool:
        """The recorder holds the last sample of every stream and all that was reported."""
        status = self.status('trial_recorder')
        return status.get('complete') == 'true' and all(
            int(status.get(f'newest {topic}', -1)) >= self.final_stamp
            for topic in RECORDED_STREAMS)

    def wait_recorded(self, timeout: float = 10.0) -> bool:
        """Wait (at most ``timeout``) for ``recorded``; False if it did not happen: loss."""
        try:
            self.spin_until(self.recorded, 'the recorder', timeout)
        except TrialError:
            return False
        return True

    def stop(self) -> dict[str, int | None]:
        self.codes = self.graph.stop(last=('trial_recorder',))
        return self.codes


@contextlib.contextmanager
def ros_context(domain: int) -> Iterator[Context]:
    """An initialised rclpy context on ``domain`` with discovery kept on this host; shut down on
    exit.

    rcl reads the discovery range and static peers from the environment, and only in
    ``rcl_init``: the ``ROS_`` variables of ``graph.ros_environment`` are set for that call and
    put back right after, so the caller's environment (another test's domain) stays as it was.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    wanted = {k: v for k, v in ros_environment(domain).items() if k.startswith('ROS_')}
    saved = {k: v for k, v in os.environ.items() if k.startswith('ROS_')}
    context = rclpy.Context()
    try:
        for key in saved.keys() - wanted.keys():
            del os.environ[key]
        os.environ.update(wanted)
        rclpy.init(context=context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
    finally:
        for key in wanted.keys() - saved.keys():
            del os.environ[key]
        os.environ.update(saved)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def set_parameters(client: Any, parameters: list[Any], spin_until: Any, what: str,
                   resend_after: float = 5.0) -> Any:
    """``client.set_parameters`` until answered (idempotent values only); the response.

    A service server can answer before its response writer has matched the client's reader
    (``services_are_ready`` sees only the request side), and that answer is lost: a request
    unanswered for ``resend_after`` seconds is sent again (seen once in CI: a trial waited its
    whole timeout for the plant's answer).
    """
    future = client.set_parameters(parameters)
    resend = time.monotonic() + resend_after

    def answered() -> bool:
        nonlocal future, resend
        if future.done():
            return True
        if time.monotonic() > resend:
            future = client.set_parameters(parameters)
            resend = time.monotonic() + resend_after
        return False

    spin_until(answered, what)
    return future.result()


def recorder_parameters(config: TrialConfig, bag: Path, storage: str = 'mcap') -> dict[str, Any]:
    """The trial recorder's parameters: sim time stamps, the trial description as metadata."""
    return {'path': str(bag), 'storage': storage, 'use_sim_time': True,
            'custom_data': json.dumps({TRIAL_METADATA_KEY: json.dumps(asdict(config))})}


def record_trial(config: TrialConfig, bag: Path | str | None = None,
                 storage: str = 'mcap') -> TrialResult:
    """Run one trial through the node graph (recording it into ``bag``); summary and data."""
    with LiveTrial(config, bag, storage) as trial:
        trial.start()
        trial.wait_finished()
        if bag is not None:
            trial.wait_recorded()
        codes = trial.stop()
        pids = trial.pids
    rec = trial.recording
    summary = summarise(config, rec)
    summary['deployment'] = config.deployment
    summary['exit_codes'] = codes
    summary['failure_logs'] = trial.graph.failure_logs  # why a node did not exit with 0
    summary['pids'] = pids
    summary['processes'] = trial.process_stats
    info = None
    if bag is not None:
        info = bag_info(Path(bag))
        summary['bag'] = info
    return TrialResult(summary, rec, info)


def run_trial(config: TrialConfig, log: Any = None, bag: Path | str | None = None,
              storage: str = 'mcap') -> dict[str, Any]:
    """Run one trial through the node graph; return its summary."""
    return record_trial(config, bag, storage).summary


def bag_info(path: Path) -> dict[str, Any]:
    """What the trial reports about its bag, from the bag's metadata alone."""
    meta = read_metadata(path)
    check = json.loads(meta['custom_data'].get(RECORDER_METADATA_KEY, '{}') or '{}')
    return {'path': str(path), 'storage': meta['storage'], 'messages': meta['messages'],
            'size_bytes': sum(f.stat().st_size for f in path.iterdir() if f.is_file()),
            'complete': bool(check.get('complete', False)), 'lost': int(check.get('lost', -1))}


def summarise(config: TrialConfig, rec: Recording) -> dict[str, Any]:
    """The trial's figures, from what the observer recorded."""
    stamps = sorted(rec.joints)
    expected = config.steps + 1
    missing = [s for s in range(0, config.steps * config.dt_ns + 1, config.dt_ns)
               if s not in rec.joints or s not in rec.human_torque or s not in rec.reference
               or s not in rec.estimates or s not in rec.energy]
    if missing:
        raise TrialError(f'{len(missing)} of {expected} samples were not observed '
                         f'(first missing stamp {missing[0]} ns)')
    times = [s * 1e-9 for s in stamps]
    # Sample 0 carries no applied torque yet; samples 1..K hold the torques of steps 0..K−1.
    human = [rec.human_torque[s] for s in stamps[1:]]
    errors = [rec.joints[s].angle - rec.reference[s] for s in stamps]
    sigma_hat = [rec.estimates[s][2] for s in stamps]
    arm = ArmParams(payload_mass=config.payload_kg)
    sigma_start = sigma = arm.sigma
    per_second = round(1e9 / config.dt_ns)
    final = rec.estimates[stamps[-1]]
    terms = dict(zip(ENERGY_NAMES, rec.energy[max(rec.energy)]))
    plant = rec.diagnostics.get('arm_plant', {})
    transient = {}
    if config.payload_step is not None:
        at, mass = config.payload_step
        arm = ArmParams(payload_mass=mass)
        sigma = arm.sigma
        first = round(at * per_second)
        window = [rec.human_torque[s] for s in stamps[first + 1:first + 1 + per_second]]
        after = stamps[min(first + per_second, len(stamps) - 1)]
        transient = {'payload_step': {
            'time_s': at, 'payload_kg': mass, 'sigma_true_after': sigma,
            'sigma_error_1s_after': relative_error(rec.estimates[after][2], sigma),
            'sigma_settle_time_s': convergence_time(times[first:], sigma_hat[first:], sigma,
                                                    0.05) - at,
            'peak_human_torque_1s_after_nm': peak(window),
            'rms_human_torque_1s_after_nm': rms(window)}}
    return {**transient,
        'controller': config.controller,
        'payload_kg': config.payload_kg,
        'duration_s': config.duration_s,
        'rate_hz': config.rate_hz,
        'reference': config.reference,
        'estimator': config.estimator,
        'human_gravity_feedforward': config.human_gravity,
        'steps': config.steps,
        'samples_observed': len(stamps),
        'rms_human_torque_nm': rms(human),
        'peak_human_torque_nm': peak(human),
        'rms_tracking_error_rad': rms(errors),
        'max_tracking_error_rad': peak(errors),
        'sigma_true': sigma,
        'sigma_hat_final': final[2],
        'sigma_error_final': relative_error(final[2], sigma),
        'sigma_error_at_1s': relative_error(sigma_hat[min(per_second, len(stamps) - 1)],
                                            sigma_start),
        'sigma_convergence_time_s': convergence_time(times, sigma_hat, sigma_start, 0.05),
        'theta_true': list(arm.theta),
        'theta_hat_final': final[:3],
        'missed_commands': int(plant.get('missed_commands', -1)),
        'stale_commands': int(plant.get('stale_commands', -1)),
        'resends': int(plant.get('resends', -1)),
        'metabolic_energy_j': terms['total'],
        'metabolic_terms_j': terms,
        'lockstep_steps_per_s': float(plant.get('lockstep_steps_per_s', 'nan')),
    }


def compare(base: TrialConfig, log: Any = print, bag_dir: Path | None = None,
            storage: str = 'mcap') -> dict[str, Any]:
    """Run unassisted, GC and AGC at one payload; the paper's Table 5 and Fig. 8 measures."""
    trials = {}
    for controller in MODES:
        config = TrialConfig(**{**asdict(base), 'controller': controller})
        log(f'  running {controller} at {base.payload_kg:g} kg ...')
        trials[controller] = run_trial(
            config, bag=None if bag_dir is None else bag_dir / controller, storage=storage)
    none = trials['none']
    reductions = {
        c: {'human_torque_rms_pct': reduction_percent(trials[c]['rms_human_torque_nm'],
                                                      none['rms_human_torque_nm']),
            'metabolic_pct': reduction_percent(trials[c]['metabolic_energy_j'],
                                               none['metabolic_energy_j'])}
        for c in ('gc', 'agc')}
    paper = PAPER_TABLE_5.get(float(base.payload_kg))
    return {'payload_kg': base.payload_kg, 'trials': trials, 'reduction': reductions,
            'paper_table_5_pct': {'gc': paper[0], 'agc': paper[1]} if paper else None,
            'paper_fig_8_high_payload_pct': dict(zip(('gc', 'agc'), PAPER_FIG_8_HIGH_PAYLOAD))}


def _format_trial(s: dict[str, Any]) -> str:
    return (f"{s['controller']:>4} {s['payload_kg']:>5g} kg"
            f"  RMS tau_h {s['rms_human_torque_nm']:7.3f} N·m"
            f"  peak {s['peak_human_torque_nm']:7.3f}"
            f"  RMS e {s['rms_tracking_error_rad']:.4f} rad"
            f"  sigma^ {s['sigma_hat_final']:.4f}/{s['sigma_true']:.4f}"
            f"  E {s['metabolic_energy_j']:7.2f} J  missed {s['missed_commands']}"
            f"  {s['lockstep_steps_per_s']:.0f} steps/s"
            + ('' if 'payload_step' not in s else
               f"\n      payload -> {s['payload_step']['payload_kg']:g} kg at "
               f"{s['payload_step']['time_s']:g} s: sigma^ error 1 s later "
               f"{100 * s['payload_step']['sigma_error_1s_after']:.2f} %, within 5 % after "
               f"{s['payload_step']['sigma_settle_time_s']:.3f} s, human torque in that second "
               f"peak {s['payload_step']['peak_human_torque_1s_after_nm']:.2f} N·m, RMS "
               f"{s['payload_step']['rms_human_torque_1s_after_nm']:.2f} N·m"))


def _format_bag(info: dict[str, Any]) -> str:
    loss = ('every message its publishers reported is in it' if info['complete']
            else f"INCOMPLETE: {info['lost']} messages lost")
    return (f"bag {info['path']} ({info['storage']}): {info['messages']} messages, "
            f"{info['size_bytes'] / 1e6:.1f} MB; {loss}")


def _format_compare(c: dict[str, Any]) -> str:
    lines = [_format_trial(t) for t in c['trials'].values()]
    paper = c['paper_table_5_pct']
    lines.append('')
    lines.append(f"Reduction vs unassisted at {c['payload_kg']:g} kg "
                 '(paper: Table 5 for RMS human torque, Fig. 8 for metabolic cost)')
    lines.append('       RMS human torque          metabolic energy')
    lines.append('       ours      paper           ours      paper (high payloads)')
    for ctrl in ('gc', 'agc'):
        r = c['reduction'][ctrl]
        p = f'{paper[ctrl]:5.0f} %' if paper else '    -  '
        fig8 = c['paper_fig_8_high_payload_pct'][ctrl]
        lines.append(f"  {ctrl:>3}  {r['human_torque_rms_pct']:6.1f} %  {p}        "
                     f"{r['metabolic_pct']:6.1f} %  {fig8:5.0f} %")
    return '\n'.join(lines)


def add_deployment_arguments(parser: argparse.ArgumentParser) -> None:
    """``--deployment SPEC`` and ``--in-process`` (checked by ``deployment_error``)."""
    parser.add_argument('--deployment', default='separate', metavar='SPEC',
                        help='which nodes share a process: '
                        f'{", ".join(NAMED)}, {IN_PROCESS} or a list such as '
                        "'plant,controller+cable,monitor' (see exosuit_control.trials.deployment)")
    parser.add_argument('--in-process', dest='deployment', action='store_const',
                        const=IN_PROCESS, help='run every node inside this process '
                        '(same as --deployment in-process)')


def bad_deployment(spec: str) -> bool:
    """Whether ``spec`` is not a deployment (saying why on stderr)."""
    if spec == IN_PROCESS:
        return False
    try:
        parse_deployment(spec)
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return True
    return False


Result = TypeVar('Result')


def run_guarded(work: Callable[[], Result]) -> tuple[Result | None, int]:
    """A command's graph work: (its result, 0); on Ctrl-C/SIGTERM (None, 130), on a
    ``TrialError`` (None, 1), each said on stderr. The graph is stopped either way."""
    try:
        return work(), 0
    except KeyboardInterrupt:
        print('interrupted; all nodes stopped', file=sys.stderr)
        return None, 130
    except TrialError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return None, 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='exosuit-trial', description=__doc__.split('\n\n')[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument('--controller', choices=MODES, default='agc')
    parser.add_argument('--payload', type=float, default=0.0, metavar='KG')
    parser.add_argument('--duration', type=float, default=4.0, metavar='S')
    parser.add_argument('--rate', type=float, default=1000.0, metavar='HZ')
    parser.add_argument('--reference', choices=REFERENCE_KINDS, default='flex')
    parser.add_argument('--estimator', choices=ESTIMATOR_KINDS, default='least_squares')
    parser.add_argument('--human-gravity', choices=('auto', 'on', 'off'), default='auto',
                        help='whether the simulated human also carries gravity '
                        '(auto: only when unassisted)')
    parser.add_argument('--payload-step', type=_payload_step, metavar='T:KG',
                        help='the payload becomes KG at sim time T s (GC is told, AGC is not)')
    parser.add_argument('--executor', choices=('events', 'single'), default='events')
    add_deployment_arguments(parser)
    parser.add_argument('--compare', action='store_true',
                        help="run none, gc and agc and print the paper's reductions")
    parser.add_argument('--summary-json', type=Path, metavar='PATH')
    parser.add_argument('--bag', type=Path, metavar='PATH',
                        help='record the trial into this bag directory (with --compare: one '
                        'bag per controller in it)')
    parser.add_argument('--storage', choices=STORAGES, default='mcap',
                        help='bag storage plugin')
    return parser


def _payload_step(text: str) -> tuple[float, float]:
    try:
        at, mass = (float(part) for part in text.split(':'))
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected T:KG, e.g. 2.0:5, got {text!r}') from None
    if at < 0 or mass < 0:
        raise argparse.ArgumentTypeError(f'T and KG must be >= 0, got {text!r}')
    return at, mass


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.payload < 0 or args.duration <= 0 or args.rate <= 0:
        print('error: --payload must be >= 0, --duration and --rate > 0', file=sys.stderr)
        return 2
    if bad_deployment(args.deployment):
        return 2
    interrupts.install()
    config = TrialConfig(controller=args.controller, payload_kg=args.payload,
                         duration_s=args.duration, rate_hz=args.rate, reference=args.reference,
                         estimator=args.estimator, gravity_feedforward=args.human_gravity,
                         executor=args.executor, deployment=args.deployment,
                         payload_step=args.payload_step)
    def work() -> dict[str, Any]:
        if args.compare:
            print(f'exosuit-trial --compare at {args.payload:g} kg '
                  f'({args.duration:g} s at {args.rate:g} Hz, {args.estimator})')
            result = compare(config, bag_dir=args.bag, storage=args.storage)
            print(_format_compare(result))
        else:
            result = run_trial(config, bag=args.bag, storage=args.storage)
            print(_format_trial(result))
            if args.bag:
                print(_format_bag(result['bag']))
        return result

    result, status = run_guarded(work)
    if result is None:
        return status
    if args.summary_json:
        args.summary_json.parent.mkdir(parents=True, exist_ok=True)
        args.summary_json.write_text(json.dumps(result, indent=2, default=_json_default) + '\n')
    return 0


def _json_default(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return None
    raise TypeError(f'cannot serialise {value!r}')


if __name__ == '__main__':
    raise SystemExit(main())
