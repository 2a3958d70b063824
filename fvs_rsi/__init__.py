"""fvs-rsi: feature-based visual servoing of a KUKA robot to a hole, over RSI."""

__version__ = "0.1.0"
