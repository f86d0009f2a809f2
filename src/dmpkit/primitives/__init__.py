"""Primitives layer: discrete (and rhythmic) DMPs built on the numerics and learning layers."""
