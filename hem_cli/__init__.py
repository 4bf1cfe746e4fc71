"""hem: parameters and predictions for hydraulic engine mounts."""

__version__ = "0.1.0"
