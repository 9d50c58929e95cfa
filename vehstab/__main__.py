"""``python -m vehstab``: the same as the ``vehstab`` command."""

from vehstab.cli.entry import main

main()
