# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Test helpers that hold the deployment key, as a real controller or transmission does.

A probe that plays a node on a command hop must prove the key like the node it stands in for
(``ros.pairing``); the key is the one the nodes under test use: ``$EXOSUIT_KEY_FILE`` (the suite
sets it per session, a ``NodeGraph`` per graph: pass ``graph.key_file``).
"""

from __future__ import annotations

from exosuit_control.control.pairing import key_path, load_key
from exosuit_control.ros.pairing import CommandProver


def prove(node, publisher, key_file=None):
    """Make ``node`` answer the challenges for ``publisher`` with the key (kept on the node)."""
    key = load_key(key_path(str(key_file or '')))
    provers = node.__dict__.setdefault('_test_provers', [])
    provers.append(CommandProver(node, publisher, key))
    return provers[-1]


def paired(node):
    """Whether the command inputs of ``node`` (a plant or a transmission) are paired."""
    return all(getattr(node, attr).trusted() for attr in ('_verifier', '_assist_source')
               if hasattr(node, attr))
