"""Type stub of dicurve (the compiled module dicurve._dicurve). Units in every docstring."""

import os
from typing import Any, Callable, Literal, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str
STATUS_NAMES: list[str]
"""Names of the point status codes, indexed by code (0 "ok", 1 "outside-mask", ...)."""

PathLike = Union[str, os.PathLike[str]]
ImageInput = Union[PathLike, "Frame", npt.NDArray[np.uint8], npt.NDArray[np.uint16], npt.NDArray[np.float32], npt.NDArray[np.float64]]
"""A frame file, a Frame, or a 2-D array: uint8/uint16 storage words (bit depth given by
``bit_depth`` or detected as for a file's words) or floats in [0, 1] (fractions of full scale)."""
MaskInput = Union[PathLike, npt.NDArray[np.bool_]]
"""A mask image (pixels brighter than half scale are measured) or a bool array (True = measured)."""

class DicurveError(Exception):
    """Every error dicurve raises (its message is the library's one line)."""

class DicurveValueError(DicurveError, ValueError):
    """A bad option, setting or input."""

class DicurveFileNotFoundError(DicurveError, FileNotFoundError):
    """A file that is not there."""

class DicurveOSError(DicurveError, OSError):
    """A file that cannot be read, decoded or written."""

class Frame:
    """A decoded frame: pixels normalised to [0, 1], its bit depth and how it was found."""
    @property
    def image(self) -> npt.NDArray[np.float32]:
        """Pixels, (height, width), fractions of full scale in [0, 1]."""
    @property
    def saturated(self) -> npt.NDArray[np.bool_]:
        """Saturated pixels (at full scale), (height, width); left out of every subset."""
    @property
    def width(self) -> int:
        """Width (px)."""
    @property
    def height(self) -> int:
        """Height (px)."""
    @property
    def bit_depth(self) -> int:
        """Bits of the sensor's codes (0 for float input)."""
    @property
    def storage(self) -> Literal["as-is", "msb-aligned"]:
        """How the codes sit in their storage words."""
    @property
    def depth_source(self) -> str:
        """Where the bit depth came from: "--bit-depth" (given), "file metadata", "pixel values", "word size"."""
    @property
    def info(self) -> dict[str, Any]:
        """Every fact of the frame (container, word_bits, bit_depth, storage, notes, ...)."""

def read_frame(path: ImageInput, *, bit_depth: Union[str, int, None] = None) -> Frame:
    """Reads and normalises a frame (TIFF, PNG, PGM/PPM, BMP, JPEG, or an array).

    ``bit_depth``: None detects it; "14" (or 14) as-is; "14msb" MSB-aligned.
    """

class Field:
    """A correlation's field on its grid. Arrays are (ny, nx), NaN where a point is not ok."""
    x: npt.NDArray[np.float64]
    """Grid point x in the reference frame (px)."""
    y: npt.NDArray[np.float64]
    """Grid point y in the reference frame (px)."""
    u: npt.NDArray[np.float64]
    """Displacement along x (px)."""
    v: npt.NDArray[np.float64]
    """Displacement along y (px)."""
    exx: npt.NDArray[np.float64]
    """Strain E_xx (dimensionless; the settings' measure, Green-Lagrange by default)."""
    eyy: npt.NDArray[np.float64]
    """Strain E_yy (dimensionless)."""
    exy: npt.NDArray[np.float64]
    """Strain E_xy (dimensionless, tensor shear)."""
    zncc: npt.NDArray[np.float64]
    """Zero-normalised cross-correlation of each match (-1..1)."""
    sigma_u: npt.NDArray[np.float64]
    """Predicted standard deviation of u (px)."""
    sigma_v: npt.NDArray[np.float64]
    """Predicted standard deviation of v (px)."""
    sigma_exx: npt.NDArray[np.float64]
    """Predicted standard deviation of E_xx (dimensionless)."""
    sigma_eyy: npt.NDArray[np.float64]
    """Predicted standard deviation of E_yy (dimensionless)."""
    sigma_exy: npt.NDArray[np.float64]
    """Predicted standard deviation of E_xy (dimensionless)."""
    subset_px: npt.NDArray[np.float64]
    """Side of the subset each point was measured with (px)."""
    status: npt.NDArray[np.uint8]
    """Status code per point (0 ok; names in ``status_names``)."""
    strain_status: npt.NDArray[np.uint8]
    """Strain status code per point (0 ok)."""
    status_names: list[str]
    """Names of the status codes, indexed by code."""
    grid: dict[str, int]
    """x0, y0, step (px), nx, ny."""
    valid: int
    """Points measured ok."""
    settings: dict[str, Any]
    """The [dic] settings used (every key, defaults filled in)."""
    timings: dict[str, float]
    """The correlation's stage timings (s)."""
    reference_index: Optional[int]
    """In a sequence, the index of the frame this one was correlated against (0 = the first)."""
    specification: list[dict[str, Any]]
    """The measurement specification table: part, item, value, unit, source per row."""
    def metadata(self) -> dict[str, Any]:
        """field.json as `dicurve correlate` writes it (without its timings)."""
    derived: dict[str, npt.NDArray[np.float64]]
    """Derived strain quantities, (ny, nx), NaN where the strain is not ok: e1 >= e2 principal
    strains (dimensionless), angle_deg (of e1 from x, degrees), max_shear, eq_strain (von Mises
    equivalent), rotation_deg (rigid rotation, degrees)."""
    def to_csv(self, columns: Optional[str] = None) -> str:
        """field.csv as `dicurve correlate` writes it: the standard columns, or ``columns`` as
        its --fields takes them ("all", "default,e1,e2"; mm columns need px_per_mm)."""
    def to_dict(self) -> dict[str, Any]:
        """Every array by name, with status_names, grid, settings and metadata."""

class DicOptions(TypedDict, total=False):
    """The keys of capture.toml's [dic] table (defaults: ``defaults()``)."""
    subset: Union[int, Literal["auto"]]  # subset size (px, odd), or "auto": per point for max_sigma
    step: int  # grid step (px)
    strain_window: Union[int, Literal["auto"]]  # strain fit window (grid points), or "auto"
    target_strain_noise: float  # strain sigma an "auto" window is chosen for (default 1e-3)
    strain_order: int  # order of the strain fit's polynomial
    strain_measure: Literal["green", "engineering", "log", "almansi"]
    reference: Literal["fixed", "incremental", "auto"]  # Correlator: how the reference moves
    roi: Optional[Tuple[int, int, int, int]]  # x0, y0, x1, y1 (px, x1/y1 exclusive)
    shapes: Sequence[dict[str, Any]]  # [[dic.shapes]] entries, added or cut in order
    prefilter: Union[float, Literal["auto"], None]  # Gaussian pre-filter sigma (px)
    min_zncc: Optional[float]  # fixed minimum ZNCC (absent: from the frames' noise)
    min_valid_share: float  # share of a subset's pixels that must remain unsaturated
    max_sigma: float  # largest predicted sigma (px) of an ok point; the target of subset="auto"
    target_sigma: float  # the same setting as max_sigma
    max_subset: Optional[int]  # largest side a subset may grow to (px)
    min_texture: Optional[float]  # texture threshold ((full scale/px)^2)
    bit_depth: Union[str, int, None]  # "auto", "14" (as-is), "14msb"

def defaults() -> dict[str, Any]:
    """Every [dic] setting at its default: the keyword options of correlate and Correlator."""

def correlate(
    reference: ImageInput,
    deformed: ImageInput,
    /,
    *,
    mask: Optional[MaskInput] = None,
    px_per_mm: Optional[float] = None,
    threads: Optional[int] = None,
    subset: Union[int, Literal["auto"]] = ...,
    step: int = ...,
    roi: Optional[Tuple[int, int, int, int]] = ...,
    shapes: Sequence[dict[str, Any]] = ...,
    **options: Any,
) -> Field:
    """The displacement and strain field of a pair, as `dicurve correlate` computes it.

    Options are the [dic] keys (``DicOptions``; unknown keys raise DicurveValueError).
    ``threads``: worker threads (default: all cores). ``px_per_mm``: scale for shapes in mm.
    """

class Correlator:
    """A reference prepared once; ``correlate(frame)`` follows a sequence of frames in order,
    each result at the reference's grid points (displacement accumulated since the reference).
    The ``reference`` option: "fixed" (default), "incremental" or "auto"."""
    def __init__(
        self,
        reference: ImageInput,
        /,
        *,
        mask: Optional[MaskInput] = None,
        px_per_mm: Optional[float] = None,
        threads: Optional[int] = None,
        **options: Any,
    ) -> None: ...
    def correlate(self, frame: ImageInput, *, field: Optional[float] = None) -> Field:
        """The next frame of the sequence. ``field``: its nominal field (MV/m, or anything
        proportional, the same for every frame); with "fixed" the previous frame's displacement
        times (field / previous field)^2 starts this one, as in `dicurve process`."""
    @property
    def settings(self) -> dict[str, Any]:
        """The [dic] settings (every key)."""

class Curvature:
    """A side view's curvature: px and 1/px; the _mm values need px_per_mm."""
    chord_px: float
    """Chord between root and free end (px)."""
    dome_px: float
    """Dome height, positive toward the top of the image (px)."""
    radius_px: float
    """c^2/(8h) + h/2, signed like the dome (px)."""
    curvature_per_px: float
    """1/R (1/px)."""
    chord_mm: Optional[float]
    """Chord (mm)."""
    dome_mm: Optional[float]
    """Dome height (mm)."""
    curvature_per_mm: Optional[float]
    """Curvature (1/mm)."""
    circle: dict[str, Any]
    """Least-squares circle: centre (px), radius_px, curvature_per_px, rms_residual_px, iterations."""
    non_circular: bool
    """The circle fit's residual exceeds the limit."""
    centre_line: npt.NDArray[np.float64]
    """Centre-line points root to tip, (n, 2) x, y (px)."""
    arc_px: npt.NDArray[np.float64]
    """Arc length of each centre-line point from the clamp face (px)."""
    kappa_per_px: npt.NDArray[np.float64]
    """kappa(s) at each centre-line point (1/px)."""
    def to_dict(self) -> dict[str, Any]:
        """Every value of the measurement (the library's names and units)."""
    def csv_row(self, file: str) -> str:
        """The row `dicurve curvature` writes for this image."""
    def kappa_profile_csv(self) -> str:
        """The kappa(s) table `dicurve curvature --profiles` writes."""

def curvature(
    image: ImageInput,
    *,
    px_per_mm: Optional[float] = None,
    bit_depth: Union[str, int, None] = None,
    threads: Optional[int] = None,
    threshold: Optional[float] = ...,
    root_side: Optional[Literal["left", "right", "top", "bottom"]] = ...,
    kappa_window_px: float = ...,
    **options: Any,
) -> Curvature:
    """Chord, dome height, radius, circle fit and kappa(s) of a side view.

    Options are the library's CurvatureOptions fields (threshold: fraction of full scale;
    root_region: [x0, y0, x1, y1] px; max_circle_rms_px; min_strip_area_px; kappa_window_px).
    """

def process(
    capture_dir: PathLike,
    out_dir: PathLike,
    *,
    reference: Optional[PathLike] = None,
    px_per_mm: Optional[float] = None,
    force: bool = False,
    shard: Optional[Tuple[int, int]] = None,
    progress: Optional[Callable[[dict[str, Any]], None]] = None,
    threads: Optional[int] = None,
) -> dict[str, Any]:
    """A capture folder end to end, as `dicurve process`; returns the run summary (frames,
    recomputed, failed, total_s (s), report, summary, warnings, failures). ``shard=(k, n)``:
    every n-th frame from the k-th; ``merge`` joins the shards."""

def merge(dest: PathLike, others: Sequence[PathLike]) -> dict[str, Any]:
    """Merges shard output folders into ``dest`` (one shard's output); returns the summary."""

def synth(
    width: int,
    height: int,
    *,
    deformation: Optional[dict[str, Any]] = None,
    speckle: Optional[dict[str, Any]] = None,
    supersample: Optional[int] = None,
    noise: Optional[float] = None,
    side: Optional[dict[str, Any]] = None,
    bits: Optional[int] = None,
    msb: bool = False,
    threads: Optional[int] = None,
) -> dict[str, Any]:
    """An analytic speckle pair with exact truth ("reference", "deformed": float32 (height,
    width) in [0, 1]; "truth"), or with ``side={...}`` a side view ("side", "truth"); with
    ``bits`` also the uint16 words a file of that depth stores ("reference_words", ...).
    ``deformation``: the library's Deformation, e.g. {"kind": "affine", ...}; noise: sigma as
    a fraction of full scale."""
