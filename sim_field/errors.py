"""sim_field's one error type for bad input, and its kind for robot profiles."""


class WorldError(ValueError):
    """A world that cannot be built as asked (unknown robot, bad timestep, a model that does not fit)."""


class ProfileError(WorldError):
    """A robot profile that cannot be used: unreadable, malformed, or naming what its model lacks."""
