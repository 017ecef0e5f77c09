"""The one error type of the protocol package: bad input that crossed (or would cross) the network."""


class ProtocolError(ValueError):
    """A message, key or gait that breaks the protocol; the text says what was wrong and what is allowed."""
