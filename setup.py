# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""ament_python package: exosuit_control (control, ros, trials) and exosuit_sim (plant models)."""

from glob import glob

from setuptools import setup

PACKAGE = 'exosuit_control'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=['exosuit_control', 'exosuit_control.console', 'exosuit_control.control',
              'exosuit_control.data', 'exosuit_control.harness', 'exosuit_control.params',
              'exosuit_control.ros', 'exosuit_control.ros.nodes', 'exosuit_control.trials',
              'exosuit_sim'],
    package_data={'exosuit_control': ['py.typed', 'ros/fastdds_profile.xml'],
                  'exosuit_control.console': ['static/*'],
                  'exosuit_sim': ['py.typed', 'data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.py')),
    ],
    # rclpy, the message packages, numpy, scipy, rosbags and mcap come from the ROS install
    # (package.xml, through rosdep) or requirements.txt in a plain venv: see README, "Set-up".
    install_requires=[],
    # opensim: tools/derive_arm26.py and the cross-check against OpenSim's metabolic probes.
    extras_require={'plots': ['matplotlib'], 'opensim': ['opensim==4.6'], 'test': ['pytest']},
    # colcon test picks its runner from tests_require: pytest, which runs test/ (setup.cfg),
    # not unittest, which finds nothing. (setuptools itself no longer knows the option.)
    tests_require=['pytest'],
    zip_safe=False,
    maintainer='exosuit_control developers',
    maintainer_email='exosuit-control@example.org',
    description='Adaptive gravity compensation of a cable-driven elbow soft exosuit (ROS 2).',
    license='Apache-2.0',
    # One Python version across setup.py, mypy.ini and ruff.toml (test_lint checks it).
    python_requires='>=3.11',
    classifiers=['Programming Language :: Python :: 3', 'Programming Language :: Python :: 3.11'],
    entry_points={
        'console_scripts': [
            'arm_plant = exosuit_control.ros.nodes.arm_plant:main',
            'agc_controller = exosuit_control.ros.nodes.agc_controller:main',
            'cable_transmission = exosuit_control.ros.nodes.cable_transmission:main',
            'metabolic_monitor = exosuit_control.ros.nodes.metabolic_monitor:main',
            'trial_recorder = exosuit_control.ros.nodes.trial_recorder:main',
            'trial_player = exosuit_control.ros.nodes.trial_player:main',
            'exosuit_suit = exosuit_control.ros.nodes.suit:main',
            # The operator console (docs/console.md): a web page that watches and steers a graph.
            'exosuit_console = exosuit_control.console.server:main',
            # The tools, by the ROS convention (`ros2 run exosuit_control exosuit_trial`) and by
            # the names they have had since the start (exosuit-trial, ...): the same programs.
            *(f'{name}{sep}{tool} = exosuit_control.trials.{tool}:main'
              for tool in ('trial', 'replay', 'sweep', 'report', 'study')
              for name, sep in (('exosuit', '_'), ('exosuit', '-'))),
        ],
    },
)
