"""seeknav's components as separate processes: ROS 2 messages over Zenoh, as rmw_zenoh sends them.

:mod:`~seeknav.nodes.keys` (key expressions and liveliness tokens), :mod:`~seeknav.nodes.transport`
(sessions, publishers, subscriptions, services), :mod:`~seeknav.nodes.protocol` (topics and
messages), the nodes (:mod:`~seeknav.nodes.robot`, :mod:`~seeknav.nodes.slam`,
:mod:`~seeknav.nodes.recognizer`, :mod:`~seeknav.nodes.planner`, :mod:`~seeknav.nodes.mission`)
and :mod:`~seeknav.nodes.launch`. Needs the ``nodes`` extra (``eclipse-zenoh``).
"""
