"""bco: Behavioral Cloning from Observation as a pipeline of stage commands."""

__version__ = "0.1.0"
