# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Trial tooling: graphs of node processes, trials, sweeps, replay, bags, results and plots."""
