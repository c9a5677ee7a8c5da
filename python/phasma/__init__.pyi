"""Type stubs of the public API (see __init__.py for the documentation)."""

from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._phasma import ArrayLike, Extent, Pixels, Rotation

__version__: str

class Map(np.ndarray):
    extent: Optional[Extent]
    def __new__(cls, image: Any, extent: Optional[Extent] = None) -> "Map": ...
    def pixel_area(self) -> float: ...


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
) -> Map: ...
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
) -> Map: ...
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
) -> Map: ...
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
    sinks: Sequence[Tuple[float, float, float]] = ...,
) -> npt.NDArray[np.uint8]: ...
def imshow(image: Any, extent: Optional[Sequence[float]] = None, ax: Any = None, **kwargs: Any) -> Any: ...
def read(path: Any, types: Union[str, Sequence[str], None] = None) -> dict[str, Any]: ...
def run(
    scene: Optional[str] = None,
    *,
    set: Optional[dict[str, Any]] = None,
    out: Any = None,
    restart: Any = None,
    threads: Optional[int] = None,
    backend: Optional[str] = None,
) -> dict[str, Any]: ...
def scenes() -> dict[str, str]: ...
