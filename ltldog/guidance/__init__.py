"""One reverse-diffusion loop with pluggable guides."""
from .cbf import CBFGuide, Superellipse, square_barrier
from .posterior import PosteriorGuide
from .refine import refine
from .regressor import ClassifierGuide, RegressorGuide
from .sample import Guide, best_of, sample, timesteps

__all__ = ["CBFGuide", "ClassifierGuide", "Guide", "PosteriorGuide", "RegressorGuide", "Superellipse", "best_of", "refine",
           "sample", "timesteps", "square_barrier"]
