"""asymq: off-policy deep RL with asymmetric critic losses (AsymQ)."""
__version__ = "0.1.0"
