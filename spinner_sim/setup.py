from glob import glob

from setuptools import find_packages, setup

PACKAGE = "spinner_sim"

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
    description="Wave-interaction model of capillary spinners, frame renderer, simulated rig node.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "sim_node = spinner_sim.sim_node:main",
            "shadow_node = spinner_sim.shadow_node:main",
        ],
        "spinner_lab.verbs": [
            "simulate = spinner_sim.cli:SimulateVerb",
            "force-profile = spinner_sim.cli:ForceProfileVerb",
            "sweep = spinner_sim.cli:SweepVerb",
            "torque-map = spinner_sim.cli:TorqueMapVerb",
            "wavefield = spinner_sim.cli:WavefieldVerb",
            "phase-model = spinner_sim.phase_model_cli:PhaseModelVerb",
            "lattice-atlas = spinner_sim.phase_model_cli:LatticeAtlasVerb",
        ],
    },
)
