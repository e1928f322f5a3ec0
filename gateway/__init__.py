"""imuscope gateway: reads an IMU stream, fuses it into an orientation and serves it to browsers."""

__version__ = "0.1.0"
