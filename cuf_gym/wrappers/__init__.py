"""Gymnasium wrappers for the cuf_gym environments."""

from .safety_shield import SafetyShield

__all__ = ["SafetyShield"]
