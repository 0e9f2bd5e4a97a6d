"""The one error type for bad scenario input: file, key path, what was expected."""


class ScenarioError(Exception):
    """A scenario file is unreadable, malformed or out of range.

    >>> str(ScenarioError("a.toml", "orbit.eccentricity", "expected a number in [0, 1)"))
    'a.toml: orbit.eccentricity: expected a number in [0, 1)'
    """

    def __init__(self, file: str, key: str, message: str):
        super().__init__(f"{file}: {key}: {message}" if key else f"{file}: {message}")
        self.file = file
        self.key = key
        self.message = message
