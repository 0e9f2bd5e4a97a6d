"""A flight software that commands nothing: the spacecraft flies passively."""

from bench.fsw.interface import Commands, FswContext, Measurements


class NullFlightSoftware:
    """Zero dipole and zero wheel torque every cycle; accepts any mode command."""

    def __init__(self, config: None, context: FswContext):
        self._mode = "PASSIVE"

    def step(self, measurements: Measurements) -> Commands:
        return Commands(mode=self._mode)

    def command_mode(self, mode: str) -> None:
        self._mode = mode
