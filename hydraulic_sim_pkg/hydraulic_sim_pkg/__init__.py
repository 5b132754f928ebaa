"""Digital twin of a hydraulic test rig.

Layout (the layout is the architecture):

- ``physics``: ROS-free component and effect models (numpy/scipy only);
- ``sim``: rig configs and the in-process lockstep runner;
- ``nodes``: thin rclpy adapters, one executable per component;
- ``io``: rosbag2 (through ``rosbags``) and HYDAC logger files;
- ``analysis``: compare, diagnose, report.

SI units inside (Pa, m^3/s, m, N, s); bar, L/min and mm only at the edges, through ``units``.
"""

__version__ = "0.1.0"
