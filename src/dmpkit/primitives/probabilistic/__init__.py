"""Probabilistic movement primitives: ProMP, ProDMP and distributions over DMP weights."""
