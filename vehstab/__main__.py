"""``python -m vehstab``: the same as the ``vehstab`` command."""

from vehstab.cli.app import app

app(prog_name="vehstab")
