"""fvs-rsi: feature-based visual servoing of a KUKA robot to a hole, over RSI, with a depth camera."""

__version__ = "0.1.0"
