"""Maps from NumPy arrays: exact mass, identical to the CLI's, zero-copy inputs, errors."""

import threading
import time

import numpy as np
import pytest

import phasma
from phasma import _phasma


def blob(n=2000, seed=1, scale=0.2, h=0.05):
    rng = np.random.default_rng(seed)
    x, y, z = rng.normal(scale=scale, size=(3, n))
    m = np.full(n, 1.0 / n)
    hh = np.full(n, h) * rng.uniform(0.5, 1.5, n)
    return x, y, z, m, hh


def test_column_density_holds_every_particles_mass():
    x, y, z, m, h = blob()
    for exact in (False, True):
        img = phasma.column_density(x, y, z, m, h, extent=(-2, 2, -2, 2), pixels=200, exact=exact)
        assert img.shape == (200, 200)
        assert img.extent == (-2.0, 2.0, -2.0, 2.0)
        assert abs(img.sum() * img.pixel_area() - m.sum()) < 1e-12 * m.sum()


def test_single_particle_peak_is_the_projected_kernel():
    # Cubic M4 spline: the column through the centre is m/h² ∫W(q) dq_z = m/h² · 3/(2π).
    # (Σ = m/h² F(0), F(0) = ∫ (1/π) w(|z|) dz over the support, = 3/(2π) for M4.)
    x = y = z = np.zeros(1)
    m, h = np.ones(1), np.full(1, 1.0)
    img = phasma.column_density(x, y, z, m, h, extent=(-0.005, 0.005, -0.005, 0.005), pixels=1,
                                exact=True, kernel="cubic")
    assert abs(img[0, 0] - 3.0 / (2.0 * np.pi)) < 1e-4


def test_2d_data_gives_the_surface_density():
    rng = np.random.default_rng(2)
    n = 1000
    x, y = rng.uniform(-0.5, 0.5, (2, n))
    m, h = np.full(n, 1e-3), np.full(n, 0.04)
    img = phasma.column_density(x, y, None, m, h, extent=(-1, 1, -1, 1), pixels=128)
    assert abs(img.sum() * img.pixel_area() - 1.0) < 1e-12


def test_rows_run_from_the_bottom_and_columns_from_the_left():
    # One particle in the upper-right quadrant lands in the last rows and columns.
    x, y, z = np.array([0.5]), np.array([0.5]), np.array([0.0])
    img = phasma.column_density(x, y, z, np.ones(1), np.full(1, 0.1), extent=(-1, 1, -1, 1),
                                pixels=(40, 20))
    assert img.shape == (20, 40)
    j, i = np.unravel_index(np.argmax(img), img.shape)
    assert j >= 10 and i >= 20


def test_rotation_by_angles_equals_rotation_by_matrix():
    x, y, z, m, h = blob()
    a = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=64,
                              rotation=(90.0, 0.0, 0.0))
    # Euler z = 90°: view = Rz(90°) r.
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    b = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=64, rotation=rz)
    assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * a.max())
    # And it is the data turned by hand.
    c = phasma.column_density(-y, x, z, m, h, extent=(-1, 1, -1, 1), pixels=64)
    assert np.allclose(a, c, rtol=1e-9, atol=1e-9 * a.max())


def test_float64_arrays_are_read_in_place_and_others_converted():
    x, y, z, m, h = blob()
    assert _phasma.reads_in_place(x)
    assert not _phasma.reads_in_place(x.astype(np.float32))
    assert not _phasma.reads_in_place(x[::2])
    # Converted inputs give the same map as their float64 copies.
    f32 = [a.astype(np.float32) for a in (x, y, z, m, h)]
    a = phasma.column_density(*f32, extent=(-1, 1, -1, 1), pixels=64)
    b = phasma.column_density(*[a64.astype(np.float64) for a64 in f32], extent=(-1, 1, -1, 1),
                              pixels=64)
    assert np.array_equal(a, b)
    big = np.repeat(x, 2)
    strided = phasma.column_density(big[::2], y, z, m, h, extent=(-1, 1, -1, 1), pixels=64)
    direct = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=64)
    assert np.array_equal(strided, direct)
    listed = phasma.column_density(list(x), y, z, m, h, extent=(-1, 1, -1, 1), pixels=64)
    assert np.array_equal(listed, direct)


def test_the_gil_is_released_while_drawing():
    x, y, z, m, h = blob(n=1_000_000, h=0.01)
    done = threading.Event()

    def draw():
        phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=1024)
        done.set()

    t = threading.Thread(target=draw)
    start = time.perf_counter()
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    elapsed = time.perf_counter() - start
    # Held, the GIL would keep this loop (one tick a millisecond at most) from running for the
    # whole render; released, it ticks at least 60 times a second of it (6% of its best).
    assert elapsed > 0.05, "the render was too quick to tell"
    assert ticks > 60 * elapsed


def test_threads_give_the_same_map():
    x, y, z, m, h = blob()
    one = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=128, threads=1)
    two = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=128, threads=2)
    assert np.allclose(one, two, rtol=1e-12, atol=1e-15)


def test_exact_and_fast_agree_for_resolved_particles():
    x, y, z, m, h = blob(h=0.1)
    fast = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=128)
    exact = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=128, exact=True)
    assert np.max(np.abs(fast - exact)) < 1e-2 * exact.max()


def test_projection_of_a_constant_is_that_constant():
    x, y, z, m, h = blob()
    rho = np.ones_like(x)
    a = np.full_like(x, 3.5)
    for weighting in ("density-weighted", "normalised"):
        img = phasma.project(x, y, z, m, h, a, rho=rho, weighting=weighting,
                             extent=(-0.3, 0.3, -0.3, 0.3), pixels=32)
        assert np.allclose(img, 3.5, rtol=1e-12)


def test_slice_needs_rho_for_a_quantity_and_cuts_at_z_slice():
    x, y, z, m, h = blob()
    with pytest.raises(ValueError, match="rho"):
        phasma.slice(x, y, z, m, h, np.ones_like(x))
    near = phasma.slice(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=64, z_slice=0.0)
    far = phasma.slice(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=64, z_slice=5.0)
    assert near.max() > 0 and far.max() == 0


@pytest.mark.parametrize(
    "change, error, words",
    [
        (dict(m=np.ones(5)), ValueError, "5 entries"),
        (dict(x=np.array([np.nan] + [0.0] * 1999)), ValueError, "not finite"),
        (dict(h=-np.ones(2000)), ValueError, "smoothing length"),
        (dict(x=np.arange(2000)), TypeError, "int64"),
        (dict(x=np.zeros((2000, 2))), ValueError, "1-D"),
        (dict(x=np.array(["a"] * 2000)), TypeError, "not accepted"),
    ],
)
def test_bad_arrays_raise_naming_the_fault(change, error, words):
    x, y, z, m, h = blob()
    args = dict(x=x, y=y, z=z, m=m, h=h)
    args.update(change)
    with pytest.raises(error, match=words):
        phasma.column_density(args["x"], args["y"], args["z"], args["m"], args["h"])


@pytest.mark.parametrize(
    "options, error, words",
    [
        (dict(kernel="gaussian"), ValueError, "unknown kernel"),
        (dict(pixels=0), ValueError, "1 to 65536"),
        (dict(pixels=(60000, 60000)), ValueError, "free memory"),
        (dict(pixels="big"), TypeError, "pixels"),
        (dict(extent=(1, -1, 0, 1)), ValueError, "extent"),
        (dict(rotation=np.eye(3) * 2), ValueError, "not a rotation"),
        (dict(plane="xw"), ValueError, "plane"),
        (dict(threads=0), ValueError, "threads"),
        (dict(backend="tpu"), ValueError, "backend"),
    ],
)
def test_bad_options_raise_naming_the_option(options, error, words):
    x, y, z, m, h = blob(n=100)
    with pytest.raises(error, match=words):
        phasma.column_density(x, y, z, m, h, **options)


def test_nan_in_a_quantity_is_refused():
    x, y, z, m, h = blob(n=100)
    q = np.ones(100)
    q[7] = np.nan
    with pytest.raises(ValueError, match="particle 7"):
        phasma.project(x, y, z, m, h, q)


def test_map_keeps_its_extent_through_arithmetic_and_imshow_uses_it():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y, z, m, h = blob()
    img = phasma.column_density(x, y, z, m, h, extent=(-1, 2, -3, 4), pixels=(30, 70))
    logged = np.log10(img + 1e-30)
    assert isinstance(logged, phasma.Map) and logged.extent == (-1.0, 2.0, -3.0, 4.0)
    fig, ax = plt.subplots()
    shown = phasma.imshow(logged, ax=ax)
    assert tuple(shown.get_extent()) == (-1.0, 2.0, -3.0, 4.0)
    assert shown.origin == "lower"
    plt.close(fig)


def test_figure_is_an_rgb_array_with_the_map_inside():
    x, y, z, m, h = blob()
    img = phasma.column_density(x, y, z, m, h, extent=(-1, 1, -1, 1), pixels=64)
    rgb = phasma.figure(img, log=True, label="column density", width=600)
    assert rgb.dtype == np.uint8 and rgb.ndim == 3 and rgb.shape[1] == 600
    bare = phasma.figure(img, style="bare", cmap="viridis")
    assert bare.shape == (64, 64, 3)
    with pytest.raises(ValueError, match="extent"):
        phasma.figure(np.asarray(img))
    with pytest.raises(ValueError, match="colour map|colormap|unknown"):
        phasma.figure(img, cmap="no-such-map")
