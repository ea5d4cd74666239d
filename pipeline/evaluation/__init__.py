"""Evaluation of planned motions against human ones: RULA scores and the comparison (§6)."""
