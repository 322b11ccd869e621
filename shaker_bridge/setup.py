from glob import glob

from setuptools import find_packages, setup

PACKAGE = "shaker_bridge"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*", "data/**/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Spinner lab software team",
    maintainer_email="lab-software@spinner-lab.org",
    description="Bath acceleration control: estimator, controller, safety, DAQ backends, node.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "shaker_node = shaker_bridge.shaker_node:main",
        ],
        "spinner_lab.verbs": [
            "shaker = shaker_bridge.cli:ShakerVerb",
            "commission = shaker_bridge.commission_cli:CommissionVerb",
        ],
        "spinner_lab.checks": [
            "daq = shaker_bridge.preflight:checks",
        ],
        "spinner_lab.shaker_backends": [
            "sim = shaker_bridge.backends.sim:SimBackend",
            "nidaqmx = shaker_bridge.backends.nidaqmx_backend:NidaqmxBackend",
            "sounddevice = shaker_bridge.backends.sounddevice_backend:SounddeviceBackend",
        ],
    },
)
