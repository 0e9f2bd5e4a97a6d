"""Environment models: the geomagnetic field (``magnetic``), atmosphere, sun, disturbances."""
