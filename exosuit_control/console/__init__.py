# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The operator console: watch and steer a running graph from a browser (docs/console.md)."""
