"""Setup for the ament_python package psm_handover."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'psm_handover'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[
        'phase_state_machine', 'phase_state_machine.*',
        'handover_node', 'handover_node.*',
        'sim_bridge', 'sim_bridge.*',
        'psm_tools', 'psm_tools.*',
    ]),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + PACKAGE + '/config/scenarios/reactive',
         glob('config/scenarios/reactive/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    # colcon test runs pytest for an ament_python package that declares it as its test extra
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='psm_handover developers',
    maintainer_email='psm-handover@example.org',
    description='Robot-to-human handover negotiated by a phase-state machine (ROS 2 Jazzy).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # ROS 2 nodes (ros2 run psm_handover <name>)
            'psm_node = handover_node.psm_node:main',
            'handover_controller = handover_node.controller_node:main',
            'sim_bridge = sim_bridge.bridge_node:main',
            'human_sim = sim_bridge.human_sim_node:main',
            'scene_publisher = handover_node.scene_node:main',
            'body_tracking_adapter = handover_node.body_tracking_node:main',
            # tools
            'psm-simulate = phase_state_machine.cli:main',
            'psm-figures = phase_state_machine.figures:main',
            'psm-bag-play = psm_tools.bag_play:main',
            'psm-bag-record = psm_tools.bag_record:main',
            'psm-render = sim_bridge.render:main',
            'psm-handover-eval = psm_tools.evaluate:main',
            'psm-handover-demo = psm_tools.demo:main',
            'psm-handover-sweep = psm_tools.sweep:main',
            'psm-handover-report = psm_tools.report:main',
            'psm-scene-figure = psm_tools.scene_figure:main',
            'psm-fault-suite = psm_tools.fault_suite:main',
            'psm-learn = psm_tools.learn:main',
            'psm-handover-negotiate = psm_tools.negotiate:main',
        ],
    },
)
