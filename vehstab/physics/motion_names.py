"""The words a config uses for a motion's codes (axis, plane, branch): a leaf module, so that
``physics.equilibria`` and ``physics.config_document`` share them without an import cycle."""

AXIS_NAMES = ("b1", "b2", "b3")
PLANE_NAMES = ("b1b3", "b2b3")
BRANCH_NAMES = ("upright", "inverted")
