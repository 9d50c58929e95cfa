"""Kept so that ``vehstab.analysis.classify`` and ``vehstab.analysis.analyze``, the paths
the README once documented, keep working: the pipeline lives in ``vehstab.pipeline``."""

from vehstab.pipeline.analysis import analyze, classify

__all__ = ["analyze", "classify"]
