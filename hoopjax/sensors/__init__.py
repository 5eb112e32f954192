"""Sensors: what the sampled controller measures (noise, encoders, velocity estimation)."""

from hoopjax.sensors._sensors import CHANNELS, VELOCITY_MODES, Noise, Sensors, SensorState

__all__ = ["CHANNELS", "VELOCITY_MODES", "Noise", "SensorState", "Sensors"]
