"""The package's one exception type for bad input."""


class ChickenInputError(ValueError):
    """A parameter or an input is outside what the model allows; the message names it."""
