"""Foot force/torque sensors, the measured ZMP, the waist IMU and the CoM."""
