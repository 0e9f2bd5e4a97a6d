"""Flight software. Sees measurement messages only; never imports mujoco or the plant."""
