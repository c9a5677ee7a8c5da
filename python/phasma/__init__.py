"""Phasma from Python: SPH maps of NumPy arrays, every snapshot Phasma reads, and runs.

The maps (``column_density``, ``project``, ``slice``) are Phasma's renderer: the same sums,
kernels and views as ``phasma render``, exact mass in the image, the GIL released while the
threads draw. They return a :class:`Map`, a 2-D ``numpy.ndarray`` (rows from the bottom) that
also carries the ``extent`` it covers, which :func:`imshow` and :func:`figure` use.

>>> import numpy as np, phasma
>>> d = phasma.read("dump_00010")                      # PHANTOM dump or Phasma snapshot
>>> sigma = phasma.column_density(d["x"], d["y"], d["z"], d["m"], d["h"],
...                               pixels=1024, kernel=d["kernel"])
>>> phasma.imshow(sigma, norm="log", cmap="inferno")    # matplotlib, right extent and origin
"""

from __future__ import annotations

import functools
import json
from typing import Any, Optional, Sequence, Tuple

import numpy as np

from . import _phasma

__all__ = [
    "Map",
    "column_density",
    "project",
    "slice",
    "figure",
    "imshow",
    "read",
    "run",
    "scenes",
]

__version__ = _phasma.__version__

Extent = Tuple[float, float, float, float]


class Map(np.ndarray):
    """A map: a 2-D float64 array, ``map[j, i]`` the pixel in row j from the bottom and column
    i from the left, with ``extent`` = (xmin, xmax, ymin, ymax) of the image plane in view
    coordinates (the data's units). Arithmetic keeps the extent (``np.log10(m).extent``)."""

    extent: Optional[Extent]

    def __new__(cls, image: np.ndarray, extent: Optional[Extent] = None) -> "Map":
        obj = np.asarray(image).view(cls)
        obj.extent = None if extent is None else tuple(float(v) for v in extent)
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.extent = getattr(obj, "extent", None)

    def pixel_area(self) -> float:
        """The area of one pixel in data units (``map.sum() * map.pixel_area()`` is the mass
        of a column-density map)."""
        x0, x1, y0, y1 = self._extent()
        return (x1 - x0) / self.shape[1] * (y1 - y0) / self.shape[0]

    def _extent(self) -> Extent:
        if self.extent is None:
            raise ValueError("this array has no extent: pass extent=(xmin, xmax, ymin, ymax)")
        return self.extent


def _map_function(native):
    @functools.wraps(native)
    def call(*args, **kwargs):
        image, extent = native(*args, **kwargs)
        return Map(image, extent)

    return call


column_density = _map_function(_phasma.column_density)
project = _map_function(_phasma.project)
slice = _map_function(_phasma.slice)  # noqa: A001 (the renderer's name for a cross section)


def _extent_of(image: Any, extent: Optional[Sequence[float]]) -> Extent:
    if extent is not None:
        if len(extent) != 4:
            raise ValueError(f"extent = {extent!r}: expected (xmin, xmax, ymin, ymax)")
        return tuple(float(v) for v in extent)  # type: ignore[return-value]
    own = getattr(image, "extent", None)
    if own is None:
        raise ValueError("the image has no extent: pass extent=(xmin, xmax, ymin, ymax)")
    return own


def figure(
    image: Any,
    extent: Optional[Sequence[float]] = None,
    *,
    cmap: str = "inferno",
    log: bool = False,
    limits: Optional[Tuple[float, float]] = None,
    label: str = "",
    x_label: str = "x",
    y_label: str = "y",
    title: str = "",
    time: Optional[float] = None,
    width: int = 800,
    style: str = "publication",
    sinks: Sequence[Tuple[float, float, float]] = (),
) -> np.ndarray:
    """Phasma's publication figure of a map, as ``phasma render`` draws it: the map in a frame
    with ticks and labels, a colour bar labelled ``label``, and the time; or the bare map
    (``style="bare"``, one pixel per cell). Returns an (height, width, 3) uint8 RGB array
    (``matplotlib.pyplot.imsave("f.png", rgb)`` writes it).

    image: a 2-D array, rows from the bottom (a :class:`Map` carries its extent);
    cmap: one of Phasma's colour maps (viridis, inferno, magma, plasma, cividis, ...);
    log: log10 scale (at most four decades below the top unless ``limits`` are given);
    limits: (lo, hi) in data units, default percentiles of the map;
    sinks: (x, y, radius) in view coordinates, drawn as dots.
    """
    ext = _extent_of(image, extent)
    data = np.ascontiguousarray(image, dtype=np.float64)
    if data.ndim != 2:
        raise ValueError(f"image: expected a 2-D array, got shape {data.shape}")
    return _phasma.figure(
        data,
        ext,
        cmap=cmap,
        log=log,
        limits=None if limits is None else (float(limits[0]), float(limits[1])),
        label=label,
        x_label=x_label,
        y_label=y_label,
        title=title,
        time=time,
        width=width,
        style=style,
        sinks=[(float(x), float(y), float(r)) for x, y, r in sinks],
    )


def imshow(image: Any, extent: Optional[Sequence[float]] = None, ax: Any = None, **kwargs: Any):
    """Shows a map with matplotlib's ``imshow``, the right way up (``origin="lower"``) over its
    extent in data units, pixels square in data units (``aspect="equal"``), on ``ax`` or
    pyplot's current axes. Other keywords go to ``imshow`` (``norm="log"`` for a log scale that
    leaves empty pixels blank). Returns the ``AxesImage``."""
    import matplotlib.pyplot as plt

    ext = _extent_of(image, extent)
    kwargs.setdefault("origin", "lower")
    kwargs.setdefault("aspect", "equal")
    kwargs.setdefault("interpolation", "nearest")
    if ax is None:
        # pyplot's own call: the image becomes the current one (plt.colorbar() finds it).
        return plt.imshow(np.asarray(image), extent=ext, **kwargs)
    return ax.imshow(np.asarray(image), extent=ext, **kwargs)


def read(path: Any, types: Optional[Sequence[str]] = None) -> dict:
    """Reads a PHANTOM dump (full or small, either byte order), a Phasma HDF5 snapshot, or a
    Gadget-style snapshot (HDF5 from Gadget-2/3/4, SWIFT, GIZMO or AREPO, multi-file ones whole;
    Gadget's binary formats 1 and 2), a tipsy file, or particles as named columns (CSV or text
    with a header line, a NumPy .npy structured array or a .npz archive of them) into a dict of
    NumPy arrays and the header, with the readers
    ``phasma render`` uses (smoothing lengths converted to Phasma's h; found from the neighbours
    where the file has none).

    Keys: ``x``, ``y``, ``z``, ``m``, ``h``, ``rho`` (float64, one value per particle drawn:
    PHANTOM's dead and accreted particles, h <= 0, are left out, as are Phasma's fixed boundary
    particles), the other quantities under their render names (``u``, ``vx``, ``vy``, ``vz``,
    ``speed``, ``pressure``, ``cs``, ``alpha``, ``divv``, ``dust_fraction``, ...), ``id`` (the
    particle's index in a PHANTOM dump), ``time`` (the redshift of a cosmological snapshot, when
    ``time_name`` is "z"), ``time_name``, ``dimension``, ``kernel`` (for the map
    functions' ``kernel``), ``sinks`` (n x 4: x, y, z, accretion radius), ``units`` (None in
    code units; else the length unit's name and g cm^-2 per code column density), ``header``,
    ``format`` ("phantom", "phantom-hdf5", "phasma", "gadget-hdf5" with ``code``,
    "gadget-binary", "tipsy", "text", "npy", "npz"), a table's own columns under their names,
    ``periodic``; PHANTOM dumps also ``arrays`` (every
    stored array by its tag, for the particles kept) and ``code_units`` (udist, umass, utime in
    cgs); two-fluid Phasma snapshots ``dust`` (the dust particles, as a dict of the same kind).

    types: particle types to keep, by the format's names: PHANTOM's "gas" (the default),
    "dust", "boundary", "star", "dark matter", "bulge", "dead"; Gadget's "gas", "dm", "disk",
    "bulge", "stars", "bh" (SWIFT's also "dm_background", "sinks", "neutrinos"); or "all".
    """
    if isinstance(types, str):
        types = [types]
    return _phasma.read(str(path), None if types is None else list(types))


def run(
    scene: Optional[str] = None,
    *,
    set: Optional[dict] = None,  # noqa: A002 (the CLI's --set)
    out: Any = None,
    restart: Any = None,
    threads: Optional[int] = None,
    backend: Optional[str] = None,
) -> dict:
    """Runs a scene as ``phasma run`` does and returns its summary (summary.json) as a dict.

    scene: a built-in name (see :func:`scenes`) or a scene file; set: overrides such as
    ``{"setup.nx": 24, "time.t_end": 0.05}`` (the CLI's ``--set``); out: the output folder
    (default ``out/NAME``); restart: a snapshot to continue from; threads: solver threads;
    backend: renderer for every map ("auto", "cpu", "gpu").

    Ctrl-C (KeyboardInterrupt) stops the run after a final snapshot, then is raised. Errors:
    ValueError for a request that cannot run (unknown scene, key or value, a set-up too large),
    FileNotFoundError for a missing scene file or snapshot, RuntimeError for a run that failed
    as it ran (an output that cannot be written, a state gone non-finite); each with the CLI's
    message.
    """
    text = _phasma.run(
        scene,
        set=set,
        out=None if out is None else str(out),
        restart=None if restart is None else str(restart),
        threads=threads,
        backend=backend,
    )
    return json.loads(text)


def scenes() -> dict:
    """The built-in scenes: {name: what it models}."""
    return dict(_phasma.scenes())
