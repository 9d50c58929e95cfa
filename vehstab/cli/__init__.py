"""Command-line interface; the entry point is ``vehstab.cli.entry:main`` (the app: ``vehstab.cli.app:app``).

One BLAS thread per process unless the user sets it.  Every matrix vehstab factors is
small (6x6 to a few hundred), so LAPACK does them one at a time and OpenBLAS's extra
threads only spin between calls: on a 2-core machine a 63-point delayed-loop sweep took
1.95 s of wall time either way, but 3.1 CPU s with two threads against 1.8 s with one,
and a 10^4-point autopilot sweep 2.27 against 2.14 CPU s (importing numpy alone 0.18
against 0.11).  ``sweep --workers`` starts processes, each of which would otherwise
start a thread per core.  This package runs before any command-line module imports numpy,
which reads the setting once; ``OPENBLAS_NUM_THREADS`` (or ``OMP_NUM_THREADS``) in the
environment wins.  The Python API (``import vehstab``) leaves BLAS as numpy sets it up.
"""

import os

if "OPENBLAS_NUM_THREADS" not in os.environ and "OMP_NUM_THREADS" not in os.environ:
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
