"""ament_python packaging for arm_tracking (src layout)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'arm_tracking'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': 'src'},
    packages=find_packages(where='src'),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.rviz')),
    ],
    python_requires='>=3.10',
    install_requires=[
        'setuptools',
        'numpy',
        'scipy',
        'pyserial',
        'matplotlib',
        'pyyaml',
        'rosbags',
        'vqf',
    ],
    # as package.xml's test_depend (the ROS pieces themselves come from a ROS 2 install)
    extras_require={
        'test': [
            'pytest',
            'hypothesis',
            'modern_robotics',
            'ruff',
            'mypy',
            'flake8',
            'pydocstyle',
        ],
    },
    zip_safe=True,
    maintainer='arm_tracking developers',
    maintainer_email='arm-tracking@example.org',
    description='IMU arm tracking evaluated against OptiTrack.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'arm-tracking = arm_tracking.cli:run_program',
            'imu_driver = arm_tracking.nodes.imu_driver:main',
            'arm_kinematics = arm_tracking.nodes.arm_kinematics:main',
            'natnet_bridge = arm_tracking.nodes.natnet_bridge:main',
            'evaluator = arm_tracking.nodes.evaluator:main',
            'simulated_devices = arm_tracking.nodes.simulated_devices:main',
        ],
    },
)
