from setuptools import find_packages, setup

PACKAGE = "spinner_lab"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        ("bin", ["scripts/spinner-lab"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Spinner lab software team",
    maintainer_email="lab-software@spinner-lab.org",
    description="Bring-up of the capillary-spinner lab: spinner-lab command, runs, recording, replay.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "spinner-lab = spinner_lab.cli:main",
        ],
        "spinner_lab.verbs": [],
    },
)
