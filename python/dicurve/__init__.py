"""dicurve: digital image correlation (DIC) and side-view curvature, with NumPy arrays.

The Rust library does all the work; this package converts arrays and calls it. Units: pixels
(px) for positions, displacements and lengths, strains dimensionless, curvature in 1/px (1/mm
with ``px_per_mm``), times in s. Option names and defaults are the library's: those of
``capture.toml``'s ``[dic]`` table for :func:`correlate` and :class:`Correlator` (see
:func:`defaults`), those of ``CurvatureOptions`` for :func:`curvature`.

Every error is a :class:`DicurveError`; bad options and inputs are also ``ValueError``
(:class:`DicurveValueError`), missing files ``FileNotFoundError``, unreadable ones ``OSError``.
Calls release the GIL while they compute, and Ctrl-C interrupts them with ``KeyboardInterrupt``
(the computation then finishes on its thread and its result is dropped).
"""

from ._dicurve import (  # noqa: F401
    STATUS_NAMES,
    Correlator,
    Curvature,
    DicurveError,
    DicurveFileNotFoundError,
    DicurveOSError,
    DicurveValueError,
    Field,
    Frame,
    __version__,
    correlate,
    curvature,
    defaults,
    merge,
    process,
    read_frame,
    synth,
)

__all__ = [
    "STATUS_NAMES",
    "Correlator",
    "Curvature",
    "DicurveError",
    "DicurveFileNotFoundError",
    "DicurveOSError",
    "DicurveValueError",
    "Field",
    "Frame",
    "correlate",
    "curvature",
    "defaults",
    "merge",
    "process",
    "read_frame",
    "synth",
]
