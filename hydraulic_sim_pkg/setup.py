from glob import glob

from setuptools import find_packages, setup

package_name = "hydraulic_sim_pkg"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools", "numpy", "scipy", "pyyaml"],
    zip_safe=True,
    maintainer="Hydraulic twin maintainers",
    maintainer_email="hydraulic-twin@example.com",
    description="Digital twin of a hydraulic test rig: physics, lockstep runner, rclpy nodes, comparison.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hydrig = hydraulic_sim_pkg.cli:main",
        ],
        # Third-party effects register here (see README, "Adding an effect").
        "hydraulic_sim.effects": [],
    },
)
