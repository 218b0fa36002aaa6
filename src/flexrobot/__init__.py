"""flexrobot: model, simulate and control flexible spatial parallel robots."""
__version__ = "0.1.0"
