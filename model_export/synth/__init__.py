"""Synthetic multi-traversal LiDAR town in the PointNetVLAD benchmark layout."""

from model_export.synth.generate import SIZES, generate

__all__ = ["SIZES", "generate"]
