"""ament_python package hfd_control: energy-optimal control allocation for a hybrid feed drive."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hfd_control'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['hfd_control', 'hfd_control.*', 'hfd_sim', 'hfd_sim.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/scenarios', glob('config/scenarios/*.yaml')),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'pyyaml'],
    zip_safe=True,
    maintainer='hfd_control developers',
    maintainer_email='hfd-control@example.org',
    description=('Proxy-based energy-optimal control allocation for an over-actuated hybrid '
                 'feed drive'),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'trajectory = hfd_control.nodes.trajectory:main',
            'controller = hfd_control.nodes.controller:main',
            'allocator = hfd_control.nodes.allocator:main',
            'saturation = hfd_control.nodes.saturation:main',
            'plant_sim = hfd_sim.plant_node:main',
            'cia402_driver = hfd_control.nodes.cia402_driver:main',
            'recorder = hfd_control.nodes.recorder:main',
            'player = hfd_control.nodes.player:main',
        ],
        # python-can finds the loopback-only UDP bus by name: can.Bus(interface='hfd_udp')
        'can.interface': [
            'hfd_udp = hfd_control.cia402.udp_bus:LoopbackUdpBus',
        ],
    },
)
