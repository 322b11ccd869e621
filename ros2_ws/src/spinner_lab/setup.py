from setuptools import find_packages, setup

PACKAGE = "spinner_lab"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*.yaml", "data/*.json", "data/plans/*.yaml", "data/syncspinners/LICENSE",
                            "data/syncspinners/*.md",
                            "data/syncspinners/*/*.csv"]},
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
            "recorder = spinner_lab.recorder:main",
            "player = spinner_lab.player:main",
            "sync_monitor = spinner_lab.live.sync_monitor_node:main",
            "view_bridge = spinner_lab.live.bridge_node:main",
        ],
        "spinner_lab.verbs": [
            "run = spinner_lab.run_cli:RunVerb",
            "analyze = spinner_lab.analyze_cli:AnalyzeVerb",
            "record = spinner_lab.session_cli:RecordVerb",
            "replay = spinner_lab.session_cli:ReplayVerb",
            "info = spinner_lab.session_cli:InfoVerb",
            "recover = spinner_lab.session_cli:RecoverVerb",
            "stop = spinner_lab.stop_cli:StopVerb",
            "check = spinner_lab.check_cli:CheckVerb",
            "calibrate-camera = spinner_lab.calibrate_camera_cli:CalibrateCameraVerb",
            "view = spinner_lab.live.view_cli:ViewVerb",
            "plan = spinner_lab.plans.plan_cli:PlanVerb",
            "sessions = spinner_lab.catalogue.sessions_cli:SessionsVerb",
        ],
        "spinner_lab.session_written": ["catalogue = spinner_lab.catalogue:notify"],
    },
)
