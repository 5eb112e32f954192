"""Gradient-based gain tuning for hoopjax (builds on hoopjax; see issue 4)."""
