"""Tool-blob segmentation, orientation normalisation and the 75 contour features of Mar et al. 2015.

``segment_tool`` → ``tool_end_mask`` (orientation by the hand-to-tooltip angle, crop to the tool's end)
→ ``contour_features``; ``tool_view_features`` chains the three.
"""

from converters.contour_features.features import (
    FEATURE_NAMES,
    ContourFeatureConfig,
    contour_features,
    features_of_contour,
    largest_contour,
    tool_view_features,
)
from converters.contour_features.orientation import ToolView, crop_tool_end, normalise_orientation, tool_end_mask
from converters.contour_features.segmentation import segment_tool
from converters.contour_features.thinning import zhang_suen

__all__ = [
    "FEATURE_NAMES",
    "ContourFeatureConfig",
    "ToolView",
    "contour_features",
    "crop_tool_end",
    "features_of_contour",
    "largest_contour",
    "normalise_orientation",
    "segment_tool",
    "tool_end_mask",
    "tool_view_features",
    "zhang_suen",
]
