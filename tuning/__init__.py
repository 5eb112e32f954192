"""Gradient-based gain tuning for hoopjax (builds on hoopjax's public API)."""
