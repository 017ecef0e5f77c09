"""The language the base station and the robot agents speak: messages, key expressions and gait spaces."""

from protocol.errors import ProtocolError
from protocol.gait_space import GAIT_SPACES, LOCUS, GaitSpace, Parameter, gait_space

__all__ = ["GAIT_SPACES", "LOCUS", "GaitSpace", "Parameter", "ProtocolError", "gait_space"]
