"""seeknav: robot navigation with recognition.

A mobile robot with a 2D laser scanner and a camera learns a target object from a few
images, recognizes it, locates it, maps the world, plans a path and drives (or walks) to it,
in the built-in simulator, on recorded logs and on real robots.

The seam types live in :mod:`seeknav.geometry` (``Pose2``, ``wrap_angle``),
:mod:`seeknav.sensors` (``LaserScan``, laser specs, ``PinholeCamera``) and
:mod:`seeknav.robot` (the ``Robot`` backend interface).
"""

import os as _os

__version__ = "0.1.0"

# OpenCV's own bound on the pixels of an image it decodes (read once, when cv2 loads): the
# same as seeknav's (seeknav.limits.MAX_PIXELS), for formats whose header seeknav does not read.
_os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(1 << 23))
