"""LTLDoG reproduction: diffusion planning under finite-trace LTL constraints."""
__version__ = "0.1.0"
