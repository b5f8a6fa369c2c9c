"""One reverse-diffusion loop with pluggable guides."""
from .posterior import PosteriorGuide
from .refine import refine
from .sample import sample, timesteps

__all__ = ["PosteriorGuide", "refine", "sample", "timesteps"]
