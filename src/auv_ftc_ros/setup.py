"""ament_python package: actuator chain, controllers, trajectories, metrics, CLI and ROS nodes."""

from glob import glob

from setuptools import find_packages, setup

package_name = "auv_ftc_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
        ("share/" + package_name + "/campaigns", glob("campaigns/*.yaml")),
        ("share/" + package_name + "/scorecards", glob("scorecards/*.yaml")),
        ("share/" + package_name + "/foxglove", glob("foxglove/*.json")),
    ],
    install_requires=["setuptools", "numpy", "pyyaml", "matplotlib"],
    extras_require={
        "test": ["pytest", "hypothesis", "scipy"],
        "dask": ["dask[distributed]==2026.8.0"],  # auv-ftc campaign --scheduler
        "foxglove": ["foxglove-sdk==0.30.3"],  # the foxglove node, auv-ftc sil --foxglove
    },
    zip_safe=False,
    maintainer="auv-ftc developers",
    maintainer_email="auv-ftc@example.org",
    description="Fixed-time adaptive NN fault-tolerant control of underactuated AUVs: SIL testbed.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "auv-ftc = auv_ftc_ros.apps.cli:main",
            "reference = auv_ftc_ros.nodes.reference:main",
            "actuator_channel = auv_ftc_ros.nodes.actuator_channel:main",
            "controller = auv_ftc_ros.nodes.controller:main",
            "foxglove = auv_ftc_ros.nodes.foxglove:main",
        ],
        # the built-in controllers, registered as any plug-in is (docs/your-controller.md)
        "auv_ftc.controllers": [
            "fxtnn = auv_ftc_ros.builders.builtin_controllers:FXTNN",
            "baseline = auv_ftc_ros.builders.builtin_controllers:BASELINE",
            "los_pid = auv_ftc_ros.builders.builtin_controllers:LOS_PID",
            "open_loop = auv_ftc_ros.builders.builtin_controllers:OPEN_LOOP",
        ],
    },
)
