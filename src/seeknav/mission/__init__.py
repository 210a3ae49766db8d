"""The missions: the humanoid landmark mission, the wheeled robot's find-object mission, and
the speech they talk with."""
