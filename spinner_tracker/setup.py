from glob import glob

from setuptools import find_packages, setup

PACKAGE = "spinner_tracker"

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
    description="Live angle and angular-speed tracking of capillary spinners from camera frames.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "tracker_node = spinner_tracker.tracker_node:main",
        ],
        "spinner_lab.verbs": [
            "track = spinner_tracker.cli:TrackVerb",
        ],
        "spinner_lab.checks": [
            "camera = spinner_tracker.preflight:checks",
        ],
        "spinner_lab.frame_sources": [
            "folder = spinner_tracker.sources.files:ImageFolderSource",
            "video = spinner_tracker.sources.files:VideoFileSource",
            "genicam = spinner_tracker.sources.genicam:GenICamSource",
            "aravis = spinner_tracker.sources.aravis:AravisSource",
        ],
    },
)
