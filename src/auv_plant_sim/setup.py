"""ament_python package: the AUV plant simulator (numerical core and, later, its ROS node)."""

from setuptools import find_packages, setup

package_name = "auv_plant_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["vehicles/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "pyyaml"],
    extras_require={"test": ["pytest", "scipy"]},
    zip_safe=False,  # the packaged vehicle files are read from the package's folder
    maintainer="auv-ftc developers",
    maintainer_email="auv-ftc@example.org",
    description="3-DOF underactuated AUV plant (eqs. (1)-(3)) with RK4 and disturbances.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["plant = auv_plant_sim.plant_node:main"]},
)
