"""A velocity command as a humanoid walk step (``VelocityCommand.as_step``)."""

from seeknav.geometry import Pose2
from seeknav.planning.follower import VelocityCommand


def test_as_step_holds_the_velocity_for_the_period():
    step = VelocityCommand(0.1, -0.5).as_step(0.4)
    assert step.is_close(Pose2(0.04, 0.0, -0.2))
