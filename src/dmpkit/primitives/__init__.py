"""Primitives layer: discrete, rhythmic and Cartesian pose DMPs, ProMPs and ProDMPs.

Also their coupling terms (obstacle avoidance, coupled limbs) and superposition, built on the
numerics and learning layers.
"""
