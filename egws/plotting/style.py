"""Sizes and colours of every egws picture."""

from __future__ import annotations

#: Figure size [in] and resolution [dots per inch] of the grasp pictures.
FIGSIZE = (8.0, 6.0)
DEFAULT_DPI = 110
#: Colour map of the facet forces: reversed viridis, so weak facets are yellow and strong ones purple.
CMAP = "viridis_r"
#: Colours of facets without a force (zero-area or not evaluated), of the weakest facet and of the hand.
NAN_COLOR = (0.72, 0.72, 0.72, 1.0)
WEAK_COLOR = (0.9, 0.0, 0.0, 1.0)
HAND_COLOR = (0.55, 0.57, 0.62, 0.22)
CONTACT_COLOR = (0.85, 0.15, 0.75)
#: Colour of the title line of a grasp that is not force closure (dark orange: a warning, not the weakest facet).
OPEN_COLOR = (0.75, 0.35, 0.0)
#: Facet forces spanning more than this ratio get a logarithmic colour scale (and the bar chart a log axis).
LOG_SPAN = 100.0
#: Length [object sizes] of the weakest push arrow and of the largest contact cone.
ARROW_LENGTH = 0.45
#: How far [object sizes] beyond the object (and its contact cones) the frame extends to show the hand.
HAND_MARGIN = 0.3
#: Azimuths [deg] between the default camera and the weakest facet's normal, in order of preference: the push
#: arrow is seen from the side.
VIEW_OFFSETS = (50.0, -50.0, 35.0, -35.0, 65.0, -65.0)
#: Segments of the circles of drawn cylinders, capsules, cones and spheres.
SEGMENTS = 18
