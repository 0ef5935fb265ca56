"""Install the devkit ament_python package: tooling for the scripts, benchmarks and tests."""

from setuptools import find_packages, setup

PACKAGE = "devkit"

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
    maintainer="GP2 Team",
    maintainer_email="gp2.team@example.com",
    description="Developer tooling: GP2 sim-mission harness, submission builder, test support.",
    license="Apache-2.0",
    tests_require=["pytest"],
)
