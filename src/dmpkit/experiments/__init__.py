"""Experiments layer: the paper's tasks, their analyses and figures."""
