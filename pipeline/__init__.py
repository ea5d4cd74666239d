"""HAMP toolkit: human arm motion patterns from motion capture to human-like robot motion.

The analysis pipeline follows the paper in ``shared/seeds`` ("Human-like motion planning of
robotic arms based on human arm motion patterns", Robotica 2022); equations are cited as
eq. N. Definitions: ``docs/method.md``; tables: README "The database".
"""

__version__ = "0.1.0"
