"""Perception shared by the converters: segmentation, surface and shape features, tracking, appearance."""
