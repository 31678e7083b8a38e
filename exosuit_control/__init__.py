# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
