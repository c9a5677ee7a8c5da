"""Type stubs of the compiled module (the public API is re-exported by ``phasma``)."""

from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Extent = Tuple[float, float, float, float]
ArrayLike = Union[npt.NDArray[np.float64], npt.NDArray[np.float32], Sequence[float]]
Pixels = Union[int, Tuple[int, int]]
Rotation = Union[Tuple[float, float, float], Sequence[Sequence[float]], npt.NDArray[np.float64]]

__version__: str

def column_density(
    x: ArrayLike,
    y: ArrayLike,
    z: Optional[ArrayLike],
    m: ArrayLike,
    h: ArrayLike,
    *,
    extent: Optional[Extent] = None,
    pixels: Optional[Pixels] = None,
    kernel: str = "cubic",
    exact: bool = False,
    plane: str = "xy",
    rotation: Optional[Rotation] = None,
    threads: Optional[int] = None,
    backend: str = "cpu",
) -> Tuple[npt.NDArray[np.float64], Extent]: ...
def project(
    x: ArrayLike,
    y: ArrayLike,
    z: Optional[ArrayLike],
    m: ArrayLike,
    h: ArrayLike,
    quantity: ArrayLike,
    *,
    rho: Optional[ArrayLike] = None,
    weighting: str = "density-weighted",
    extent: Optional[Extent] = None,
    pixels: Optional[Pixels] = None,
    kernel: str = "cubic",
    exact: bool = False,
    plane: str = "xy",
    rotation: Optional[Rotation] = None,
    threads: Optional[int] = None,
    backend: str = "cpu",
) -> Tuple[npt.NDArray[np.float64], Extent]: ...
def slice(
    x: ArrayLike,
    y: ArrayLike,
    z: ArrayLike,
    m: ArrayLike,
    h: ArrayLike,
    quantity: Optional[ArrayLike] = None,
    *,
    rho: Optional[ArrayLike] = None,
    normalise: bool = False,
    z_slice: float = 0.0,
    extent: Optional[Extent] = None,
    pixels: Optional[Pixels] = None,
    kernel: str = "cubic",
    exact: bool = False,
    plane: str = "xy",
    rotation: Optional[Rotation] = None,
    threads: Optional[int] = None,
    backend: str = "cpu",
) -> Tuple[npt.NDArray[np.float64], Extent]: ...
def figure(
    image: npt.NDArray[np.float64],
    extent: Extent,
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
    sinks: Sequence[Tuple[float, float, float]] = ...,
) -> npt.NDArray[np.uint8]: ...
def read(path: str, types: Optional[Sequence[str]] = None) -> dict[str, Any]: ...
def run(
    scene: Optional[str] = None,
    *,
    set: Optional[dict[str, Any]] = None,
    out: Optional[str] = None,
    restart: Optional[str] = None,
    threads: Optional[int] = None,
    backend: Optional[str] = None,
) -> str: ...
def reads_in_place(a: Any) -> bool: ...
def scenes() -> list[Tuple[str, str]]: ...
