# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Bare rclpy baseline: the graph's control loop with nothing but rclpy in it.

Three nodes with the graph's loop topics, message types and QoS profiles
(``exosuit_control.ros.qos``; the only other project modules used are ``looptiming``, which
measures the loop exactly as the plant does, and ``params.table`` for the timing choices) and
no model, parsing, validation or logging:

* ``bare_plant`` publishes /clock, /human_torque, /elbow/acceleration, /joint_states and
  /human/reference, in the plant's order (same types, same array sizes) and subscribes
  /motor_torque_cmd;
* ``bare_controller`` joins /joint_states, /elbow/acceleration, /human_torque by stamp and
  publishes /assist_torque_cmd and /agc/estimate;
* ``bare_transmission`` joins /assist_torque_cmd and /joint_states and publishes
  /motor_torque_cmd.

``--timing lockstep``: the plant publishes sample k when the command for sample k − 1 arrives
(republishing after 50 ms without an answer, as the plant does at start-up);
``--timing realtime``: a wall timer steps at ``--rate``. The plant writes a JSON result
(steps/s, and in realtime the same ``LoopTiming`` summary the project's plant reports) to
``--result`` and keeps spinning until stopped. ``--nodes`` picks which of the three run in this
process (one executor). ``--wire``: the same loop on raw subscriptions, publishing bytes
(``exosuit_control.ros.wire``, the project's fast path), only reading each message's stamp: the
ceiling of that technique, for comparison; the baseline proper is without it. ``--ping``: one
message per hop (/joint_states → /assist_torque_cmd → /motor_torque_cmd), the kind of loop
behind the figures quoted in issue 6.

    python bench/bare.py --nodes plant,controller,transmission --steps 4000 --result r.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import struct
import sys
import time

from exosuit_control.params.table import TIMINGS
from exosuit_control.ros import qos, wire
from exosuit_control.ros.looptiming import LoopTiming
from geometry_msgs.msg import AccelStamped, WrenchStamped
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

ROLES = ('plant', 'controller', 'transmission')
NS = 1_000_000_000
WIRE = False
"""``--wire``: raw subscriptions and bytes (``exosuit_control.ros.wire``), as the nodes."""
PING = False
"""``--ping``: one message per hop (joint state → assist → motor), no other topic."""
_SEC_NANOSEC = struct.Struct('<iI')
_JOINT_NAMES = ('elbow', 'motor')
_ESTIMATE_NAMES = ('inertia', 'damping', 'sigma', 'prediction_error')


def _stamp(msg) -> int:
    if WIRE:
        sec, nanosec = _SEC_NANOSEC.unpack_from(msg, 4)  # every message here starts so
        return sec * NS + nanosec
    stamp = msg.header.stamp
    return stamp.sec * NS + stamp.nanosec


def _set_stamp(stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(ns, NS)


class BarePlant(Node):
    def __init__(self, steps: int, rate_hz: float, realtime: bool, result: Path,
                 settle_s: float, **options) -> None:
        super().__init__('bare_plant', **options)
        self.steps, self.realtime, self.result = steps, realtime, result
        self.dt_ns = round(1e9 / rate_hz)
        self.pub_clock = self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
        self.pub_human = self.create_publisher(WrenchStamped, '/human_torque', qos.STATE)
        self.pub_accel = self.create_publisher(AccelStamped, '/elbow/acceleration', qos.STATE)
        self.pub_ref = self.create_publisher(JointState, '/human/reference', qos.STATE)
        self.pub_joint = self.create_publisher(JointState, '/joint_states', qos.STATE)
        self.sub = self.create_subscription(WrenchStamped, '/motor_torque_cmd', self.on_command,
                                            qos.COMMAND, raw=WIRE)
        self.msg_clock, self.msg_human = ClockMsg(), WrenchStamped()
        self.msg_accel = AccelStamped()
        self.msg_ref = JointState(name=['elbow'], position=[0.0], velocity=[0.0])
        self.msg_joint = JointState(name=['elbow', 'motor'], position=[0.0, 0.0],
                                    velocity=[0.0, 0.0], effort=[0.0, 0.0])
        self.step = 0
        self.t0_ns = 0
        self.started = self.finished = False
        self.answered = -1
        self.missed = 0
        self.resends = 0
        self.timing = LoopTiming(self.dt_ns * 1e-9, steps + 1)
        self.wall_start = self.cpu_start = self.mono_start = 0.0
        self.last_publish = 0.0
        self.settle_s = settle_s
        self.matched_at: float | None = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.steady = steady
        self.start_timer = self.create_timer(0.01, self.try_start, clock=steady)
        if not realtime:
            self.create_timer(0.025, self.resend, clock=steady)

    def matched(self) -> bool:
        if PING:
            return (self.pub_joint.get_subscription_count() >= 1
                    and self.sub.get_publisher_count() >= 1
                    and self.count_publishers('/assist_torque_cmd') >= 1)
        return (self.pub_joint.get_subscription_count() >= 2
                and self.pub_accel.get_subscription_count() >= 1
                and self.pub_human.get_subscription_count() >= 1
                and self.sub.get_publisher_count() >= 1
                and self.count_publishers('/assist_torque_cmd') >= 1)

    def try_start(self) -> None:
        if self.started:
            return
        if self.matched_at is None:
            if self.matched():
                self.matched_at = time.monotonic()
            return
        if time.monotonic() - self.matched_at < self.settle_s:
            return
        self.start_timer.cancel()
        self.started = True
        self.wall_start = time.perf_counter()
        self.mono_start = time.monotonic()
        self.cpu_start = time.process_time()
        if self.realtime:
            self.t0_ns = self.get_clock().now().nanoseconds
            self.create_timer(self.dt_ns * 1e-9, self.tick, clock=self.steady)
        self.publish()

    def publish(self) -> None:
        stamp = self.t0_ns + self.step * self.dt_ns
        x = self.step * 1e-6
        if PING:
            if WIRE:
                self.pub_joint.publish(wire.joint_state(stamp, _JOINT_NAMES, (x, x), (x, x),
                                                        (x, x)))
            else:
                j = self.msg_joint
                _set_stamp(j.header.stamp, stamp)
                j.position[0] = x
                self.pub_joint.publish(j)
        elif WIRE:
            self.pub_clock.publish(wire.clock(stamp))
            self.pub_human.publish(wire.stamped_z(stamp, x))
            self.pub_accel.publish(wire.stamped_z(stamp, x))
            self.pub_joint.publish(wire.joint_state(stamp, _JOINT_NAMES, (x, x), (x, x), (x, x)))
            self.pub_ref.publish(wire.joint_state(stamp, ('elbow',), (x,), (x,)))
        else:
            self._publish_messages(stamp, x)
        self.last_publish = now = time.perf_counter()
        if self.realtime:
            self.timing.published(self.step, now)

    def _publish_messages(self, stamp: int, x: float) -> None:
        _set_stamp(self.msg_clock.clock, stamp)
        self.pub_clock.publish(self.msg_clock)
        m = self.msg_human
        _set_stamp(m.header.stamp, stamp)
        m.wrench.torque.z = x
        self.pub_human.publish(m)
        a = self.msg_accel
        _set_stamp(a.header.stamp, stamp)
        a.accel.angular.z = x
        self.pub_accel.publish(a)
        j = self.msg_joint
        _set_stamp(j.header.stamp, stamp)
        j.position[0] = j.velocity[0] = j.effort[0] = x
        j.position[1] = j.velocity[1] = j.effort[1] = x
        self.pub_joint.publish(j)
        r = self.msg_ref
        _set_stamp(r.header.stamp, stamp)
        r.position[0] = r.velocity[0] = x
        self.pub_ref.publish(r)

    def on_command(self, msg: WrenchStamped) -> None:
        if not self.started or self.finished:
            return
        sample = (_stamp(msg) - self.t0_ns) // self.dt_ns
        if self.realtime:
            self.timing.answered(sample, time.perf_counter())
            if sample == self.step:
                self.answered = sample
        elif sample == self.step:
            self.advance()

    def tick(self) -> None:
        if self.finished:
            return
        self.timing.tick(self.step + 1, time.perf_counter())
        if self.answered != self.step:
            self.missed += 1
        self.advance()

    def advance(self) -> None:
        self.step += 1
        self.publish()
        if self.step >= self.steps:
            self.finish()

    def resend(self) -> None:
        if self.started and not self.finished and time.perf_counter() - self.last_publish > 0.05:
            self.resends += 1
            self.publish()

    def finish(self) -> None:
        self.finished = True
        wall = time.perf_counter() - self.wall_start
        result = {'steps': self.step, 'wall_s': wall, 'steps_per_s': self.step / wall,
                  'cpu_pct': 100.0 * (time.process_time() - self.cpu_start) / wall,
                  'mono_start': self.mono_start, 'mono_end': time.monotonic(),
                  'missed': self.missed, 'resends': self.resends}
        if self.realtime:
            result.update(self.timing.summary())
        tmp = self.result.with_suffix('.tmp')
        tmp.write_text(json.dumps(result))
        tmp.replace(self.result)


class BareController(Node):
    def __init__(self, **options) -> None:
        super().__init__('bare_controller', **options)
        self.pub_cmd = self.create_publisher(WrenchStamped, '/assist_torque_cmd', qos.COMMAND)
        self.pub_est = self.create_publisher(JointState, '/agc/estimate', qos.STATE)
        self.msg_cmd = WrenchStamped()
        self.msg_est = JointState(name=['inertia', 'damping', 'sigma', 'prediction_error'],
                                  position=[0.0] * 4)
        self.stamps = [-1, -1, -1]
        inputs = ((JointState, '/joint_states'), (AccelStamped, '/elbow/acceleration'),
                  (WrenchStamped, '/human_torque'))
        for index, (msg_type, topic) in enumerate(inputs[:1] if PING else inputs):
            self.create_subscription(msg_type, topic, self._callback(index), qos.LOOP_INPUT,
                                     raw=WIRE)

    def _callback(self, index: int):
        stamps = self.stamps

        def callback(msg) -> None:
            stamp = stamps[index] = _stamp(msg)
            if PING or stamps[0] == stamps[1] == stamps[2]:
                if WIRE:
                    self.pub_cmd.publish(wire.stamped_z(stamp, 0.5))
                    self.pub_est.publish(wire.joint_state(stamp, _ESTIMATE_NAMES,
                                                          (0.0, 0.0, 1.0, 0.0)))
                else:
                    self.answer(msg.header.stamp)
        return callback

    def answer(self, stamp) -> None:
        c = self.msg_cmd
        c.header.stamp = stamp
        c.wrench.torque.z = 0.5
        self.pub_cmd.publish(c)
        e = self.msg_est
        e.header.stamp = stamp
        e.position[2] = 1.0
        self.pub_est.publish(e)


class BareTransmission(Node):
    def __init__(self, **options) -> None:
        super().__init__('bare_transmission', **options)
        self.pub = self.create_publisher(WrenchStamped, '/motor_torque_cmd', qos.COMMAND)
        self.msg = WrenchStamped()
        self.stamps = [-1, -1]
        self.create_subscription(WrenchStamped, '/assist_torque_cmd', self._callback(0),
                                 qos.COMMAND, raw=WIRE)
        if not PING:
            self.create_subscription(JointState, '/joint_states', self._callback(1),
                                     qos.LOOP_INPUT, raw=WIRE)

    def _callback(self, index: int):
        stamps = self.stamps

        def callback(msg) -> None:
            stamp = stamps[index] = _stamp(msg)
            if PING or stamps[0] == stamps[1]:
                if WIRE:
                    self.pub.publish(wire.stamped_z(stamp, 0.1))
                    return
                m = self.msg
                m.header.stamp = msg.header.stamp
                m.wrench.torque.z = 0.1
                self.pub.publish(m)
        return callback


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--nodes', default=','.join(ROLES),
                        help=f'comma-separated roles in this process, of {ROLES}')
    parser.add_argument('--timing', choices=TIMINGS, default='lockstep')
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--steps', type=int, default=4000)
    parser.add_argument('--executor', choices=('events', 'single'), default='events')
    parser.add_argument('--settle', type=float, default=0.5,
                        help='wall time between all readers matching and the first step (s)')
    parser.add_argument('--result', type=Path, default=Path('bare-result.json'))
    parser.add_argument('--wire', action='store_true',
                        help='raw subscriptions and serialised publishing (ros.wire)')
    parser.add_argument('--ping', action='store_true',
                        help="one message per hop instead of the graph's topics")
    args = parser.parse_args(argv)
    global WIRE, PING
    WIRE, PING = args.wire, args.ping
    roles = args.nodes.split(',')
    rclpy.init()
    nodes: list[Node] = []
    try:
        for role in roles:
            if role == 'plant':
                nodes.append(BarePlant(args.steps, args.rate, args.timing == 'realtime',
                                       args.result, args.settle))
            elif role == 'controller':
                nodes.append(BareController())
            elif role == 'transmission':
                nodes.append(BareTransmission())
            else:
                parser.error(f'unknown role {role!r}')
        executor = (EventsExecutor() if args.executor == 'events'
                    else SingleThreadedExecutor())
        for node in nodes:
            executor.add_node(node)
        context = nodes[0].context
        idle = Future()  # as exosuit_control.ros.nodes.runner.spin (see there why)
        while context.ok():
            executor.spin_until_future_complete(idle, timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
