"""washout: motion cueing for flight simulators."""
__version__ = "0.1.0"
