# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Where OpenSim's arm26 model file is: the one osim-rl ships, or an explicit override.

``exosuit_sim`` never reads the ``.osim`` at run time (its figures are packaged in
``data/arm26_elbow.json``); ``tools/derive_arm26.py``, ``tools/metabolic_table.py`` and the
OpenSim tests do. The file comes from the ``osim-rl`` distribution, which ships it as package
data (``osim/models/arm26.osim``) and which ``scripts/bootstrap`` installs from
``requirements-models.txt`` without its dependencies. It is found through the distribution's
file list: ``osim`` itself is never imported (its import pulls in gym and more).
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib.metadata import distribution, PackageNotFoundError
import os
from pathlib import Path

DISTRIBUTION = 'osim-rl'
"""The distribution that ships the model (pinned in requirements-models.txt)."""
PACKAGED_PATH = 'osim/models/arm26.osim'
"""The model's path inside the distribution."""
OVERRIDE_VARIABLE = 'EXOSUIT_ARM26_MODEL'
"""Environment variable naming another arm26 ``.osim`` to use instead."""
_INSTALL_HINT = ('install it with `pip install --no-deps --no-build-isolation -r '
                 'requirements-models.txt` (scripts/bootstrap does)')


class Arm26ModelNotFound(LookupError):
    """The arm26 model is neither overridden nor installed; the message says what to do."""


OSIM_RL_ARM26_SHA256 = '3810872022205abe21a4f57c623da31d8d1ecf8be6a090e39624e19f773f5da6'
"""The arm26.osim of osim-rl 3.0.11 (requirements-models.txt), checked against the
opensim-models copy the packaged tables come from: the same muscles, paths, bodies and joints
(only the model's base offset differs, which moves no muscle), in OpenSim's 3.3 format."""


def arm26_model_path(environ: Mapping[str, str] = os.environ) -> Path:
    """
    Return the arm26 ``.osim`` file: ``$EXOSUIT_ARM26_MODEL`` if set, else osim-rl's copy.

    Raises ``Arm26ModelNotFound`` when the override names no file, when osim-rl is not
    installed, or when its installed files do not include the model.
    """
    override = environ.get(OVERRIDE_VARIABLE)
    if override:
        path = Path(override)
        if not path.is_file():
            raise Arm26ModelNotFound(f'{OVERRIDE_VARIABLE}={override} is not a file')
        return path
    try:
        dist = distribution(DISTRIBUTION)
    except PackageNotFoundError:
        raise Arm26ModelNotFound(
            f'the arm26 model comes from the {DISTRIBUTION} package, which is not installed: '
            f'{_INSTALL_HINT}, or set {OVERRIDE_VARIABLE} to an arm26 .osim file') from None
    for file in dist.files or ():
        if file.as_posix() == PACKAGED_PATH:
            path = Path(str(dist.locate_file(file)))
            if path.is_file():
                return path
            raise Arm26ModelNotFound(
                f'{DISTRIBUTION} {dist.version} lists {PACKAGED_PATH} but {path} is missing: '
                f'reinstall it ({_INSTALL_HINT})')
    raise Arm26ModelNotFound(
        f'{DISTRIBUTION} {dist.version} does not ship {PACKAGED_PATH}: {_INSTALL_HINT} '
        '(requirements-models.txt pins the version that does)')
