"""Install the sim_drake ament_python package: library, launch, robots files, console script."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "sim_drake"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "README.md"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    package_data={PACKAGE: ["fastdds_discovery.xml"]},
    zip_safe=True,
    maintainer="GP2 Team",
    maintainer_email="gp2.team@example.com",
    description=(
        "Headless Drake simulation of N Husarion ROSbots behind the real GP2 topics "
        "(cmd_vel in; odometry/filtered, ground_truth/odom, TF and /clock out)."
    ),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["drake_sim = sim_drake.node:main"]},
)
