"""Setup script of the ``fleet`` ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "fleet"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # The dashboard of `fleet serve --http` (fleet/http/static), read with importlib.resources.
    package_data={"fleet.http": ["static/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        # `fleet` on PATH after sourcing (console scripts go to lib/fleet for ros2 run).
        ("bin", ["bin/fleet"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="GP2 Team",
    maintainer_email="gp2.team@example.com",
    description="Mission runner and dispatcher for fleets of GP2 robots (YAML missions, cancels, "
    "reports, Drake bring-up).",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "fleet = fleet.cli:main",
            "mission_runner = fleet.cli:runner_main",
            "fleet_servers = fleet.ros.servers:main",
        ],
    },
)
