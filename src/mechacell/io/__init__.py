"""Readers for measured data (hysteresis loops, later jog files)."""

from .measurements import LoopData, read_loop

__all__ = ["LoopData", "read_loop"]
