"""Command-line interface; the entry point is ``vehstab.cli.app:app``."""
