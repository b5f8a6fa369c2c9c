"""One reverse-diffusion loop with pluggable guides."""
from .posterior import PosteriorGuide
from .refine import refine
from .regressor import ClassifierGuide, RegressorGuide
from .sample import Guide, sample, timesteps

__all__ = ["ClassifierGuide", "Guide", "PosteriorGuide", "RegressorGuide", "refine", "sample", "timesteps"]
