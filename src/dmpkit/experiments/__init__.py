"""Experiments layer: the tasks of Schaal (2006), their analyses and figures."""
