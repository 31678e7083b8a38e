# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Named QoS profiles for every topic of the graph, in one place.

* ``STATE``: every sample stream of the loop, for its writers: the plant's samples (joint
  state, acceleration, human torque, reference, the truth) and the streams derived from them
  (the controller's estimate, the monitor's energy, activations and reserve torque). Reliable,
  so nothing is lost; ``OBSERVER_DEPTH`` samples of history, so a reliable writer can still
  resend to an observer that fell behind for a while. Volatile: a reader that joins a running
  trial (``ros2 topic echo /agc/estimate``, which takes the durability its writers offer) gets
  the current samples, not seconds-old history, and no "message was lost" for history the
  writer no longer holds (transient-local derived streams did both: issue 21). So nothing is
  missed at the start of a trial, the plant starts stepping only once every subscriber the
  graph shows has matched its writers (``arm_plant``'s ``autostart``, ``min_subscribers``);
  the derived streams' writers cannot wait so (they answer the plant's samples), so they
  report how many readers they have matched (``matched <topic>`` in /diagnostics, at once on
  every change) and a trial starts the plant only once those cover every reader of the trial
  (``trials.live.LiveTrial.start``).
* ``OBSERVE``: what passive observers (metabolic monitor, trial observer) read the sample
  streams with: as ``STATE``, but KEEP_ALL, so a reader starved of CPU for a while still loses
  nothing — Fast DDS's own threads take samples into the reader's history whatever the Python
  side is doing, and nothing is ever evicted from it unread.
* ``LOOP_INPUT``: the same topics as read by the control loop (controller, cable): reliable and
  volatile, so a node that (re)starts mid-trial acts on fresh samples, never on history.
* ``COMMAND``: torque commands and diagnostics. Reliable, volatile: the loop acts on the newest
  command (a stale one is dropped by its stamp). ``RECORD_DEPTH`` deep, because a reliable
  writer can only resend what its history still holds: a recorder that falls behind for a moment
  (the trial recorder) must still get every command.
* ``CONSOLE``: what the operator console reads the sample streams with: best effort, the newest
  sample only, volatile. The writers never wait for it or resend to it, and a console that reads
  20 times a second takes the newest sample and nothing else: DDS decimates, the loop never
  notices (a reliable writer serves a best-effort reader without acknowledgements).
* ``PAIRING``: the command hops' challenges and proofs (``ros.pairing``): reliable, volatile,
  a few deep (a proof is for a nonce asked just now; a lost one is asked again).
* ``CLOCK``: /clock, reliable, ``RECORD_DEPTH`` deep for the same reason; it also matches
  rclpy's own best-effort /clock subscription that ``use_sim_time`` creates.

``LOOP_INPUT`` and ``STATE`` readers share one publisher.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

OBSERVER_DEPTH = 2000
RECORD_DEPTH = OBSERVER_DEPTH

STATE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=OBSERVER_DEPTH,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
OBSERVE = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=OBSERVER_DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
LOOP_INPUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
                   reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
CONSOLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)
PAIRING = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=8,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
