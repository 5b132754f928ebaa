"""Topic contract of the hydraulic rig twin."""
