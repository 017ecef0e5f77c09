"""The one error type of the protocol package: bad input that crossed (or would cross) the network."""


class ProtocolError(ValueError):
    """A message, key or gait that does not follow the protocol. The text says what was wrong and what is allowed."""
