"""A controller node of one's own for the active_suspension testbed (ament_python)."""

from setuptools import setup

PACKAGE = 'external_controller'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Active Suspension Maintainers',
    maintainer_email='maintainers@active-suspension.dev',
    description='Template: a skyhook controller node for the active_suspension testbed.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'skyhook = external_controller.skyhook:main',
            'skyhook_realtime = external_controller.skyhook_realtime:main',
        ],
    },
)
