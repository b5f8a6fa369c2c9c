"""Datasets: generation, storage (Minari), windows and normalisers."""
