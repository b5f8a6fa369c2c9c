"""One reverse-diffusion loop with pluggable guides."""
from .posterior import PosteriorGuide
from .sample import sample, timesteps

__all__ = ["PosteriorGuide", "sample", "timesteps"]
