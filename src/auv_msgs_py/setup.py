"""ament_python package: the auv-ftc topic/message contract and message <-> numpy converters."""

from setuptools import find_packages, setup

package_name = "auv_msgs_py"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # the DDS profile of a local graph (auv_msgs_py/transport.py)
    package_data={package_name: ["fastdds_loopback_udp.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "pyyaml"],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="auv-ftc developers",
    maintainer_email="auv-ftc@example.org",
    description="Topic names, QoS, message types and converters shared by every auv-ftc node.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
