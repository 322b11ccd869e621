from setuptools import find_packages, setup

PACKAGE = "spinner_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Spinner lab software team",
    maintainer_email="lab-software@spinner-lab.org",
    description="Ground floor of the capillary-spinner lab: validation, conventions, verb base, node helpers.",
    license="MIT",
)
