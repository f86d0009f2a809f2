"""Data layer: trajectories, differentiation, files."""

from dmpkit.data.trajectory import Trajectory

__all__ = ["Trajectory"]
