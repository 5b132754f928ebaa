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
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    # hydraulic_msgs_py: the topic contract (topics, QoS, CDR codecs), installed beside it
    install_requires=["setuptools", "hydraulic_msgs_py", "numpy", "scipy", "pyyaml"],
    zip_safe=True,
    maintainer="Hydraulic twin maintainers",
    maintainer_email="hydraulic-twin@example.com",
    description="Digital twin of a hydraulic test rig: physics, lockstep runner, rclpy nodes, "
    "comparison with measurements.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hydrig = hydraulic_sim_pkg.cli:main",
            # ROS 2 node suite (nodes/): lockstep nodes, recorder, player, monitor, launcher
            "lockstep_node = hydraulic_sim_pkg.nodes.entry:lockstep_node",
            "pump_node = hydraulic_sim_pkg.nodes.entry:pump_node",
            "valve_node = hydraulic_sim_pkg.nodes.entry:valve_node",
            "actuator_node = hydraulic_sim_pkg.nodes.entry:actuator_node",
            "pressure_sensor_node = hydraulic_sim_pkg.nodes.entry:pressure_sensor_node",
            "impact_node = hydraulic_sim_pkg.nodes.entry:impact_node",
            "command_node = hydraulic_sim_pkg.nodes.entry:command_node",
            "tank_node = hydraulic_sim_pkg.nodes.entry:tank_node",
            "residual_monitor_node = hydraulic_sim_pkg.nodes.entry:residual_monitor_node",
            "bag_recorder = hydraulic_sim_pkg.nodes.entry:bag_recorder",
            "bag_player = hydraulic_sim_pkg.nodes.entry:bag_player",
            "pressure_replay_driver = hydraulic_sim_pkg.nodes.entry:pressure_replay_driver",
            "rig_launch = hydraulic_sim_pkg.nodes.launcher:main",
            "rig_params = hydraulic_sim_pkg.nodes.params:main",
        ],
        # Third-party effects register here (see README, "Adding an effect").
        "hydraulic_sim.effects": [],
    },
)
