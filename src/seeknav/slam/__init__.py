"""SLAM and estimation: EKF-SLAM with recognized landmarks, target localization from camera and
laser, linear triangulation and filter-consistency measures.

Modules (import them directly; this package imports nothing on its own):

- :mod:`seeknav.slam.ekf`: EKF-SLAM (robot pose and point landmarks), motion and range-bearing
  models with analytic Jacobians, nearest-neighbour and JCBB data association, dynamic landmarks.
- :mod:`seeknav.slam.observation`: the range-bearing observation that the estimators share.
- :mod:`seeknav.slam.target`: a recognized object's outline plus the laser scan -> an observation.
- :mod:`seeknav.slam.triangulation`: DLT triangulation of a 3D point from several views.
- :mod:`seeknav.slam.consistency`: NEES and its chi-square bounds.
- :mod:`seeknav.slam.errors`: the typed failures of these modules.
"""
