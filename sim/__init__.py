"""The droplet simulation: density fields, surface extraction, shape, movement, contact, world.

Advances on device time only (fixed substeps); no wall clock, no unseeded randomness.
"""
