"""Numerics layer: phase (canonical) systems, basis functions and exact linear integration."""
