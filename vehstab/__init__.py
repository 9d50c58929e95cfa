"""vehstab: stability of steady motions of underwater vehicles (Leonard 1997)."""

__version__ = "0.1.0"
