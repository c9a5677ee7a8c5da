"""The same data through Python and through `phasma render`: identical grids and figures."""

import numpy as np
import pytest

import phasma


def cli_grid(cli, tmp_path, dump, *sets):
    args = ["render", dump, "-o", tmp_path, "--backend", "cpu", "--set", "raw=true",
            "--set", "name=map"]
    for s in sets:
        args += ["--set", s]
    cli(*args)
    return np.load(tmp_path / "map_00000.npy"), tmp_path / "map_00000.png"


def test_column_density_and_its_figure_match_the_cli(cli, dumps, tmp_path):
    dump = dumps / "sod_nx32_00020"
    grid, png = cli_grid(cli, tmp_path, dump, "pixels=[96,80]")
    d = phasma.read(dump)
    img = phasma.column_density(d["x"], d["y"], d["z"], d["m"], d["h"], pixels=(96, 80),
                                kernel=d["kernel"])
    assert img.shape == grid.shape == (80, 96)
    assert np.array_equal(np.asarray(img), grid)
    # The CLI's default figure: log scale, "column density", the time.
    import matplotlib.image

    written = np.round(matplotlib.image.imread(png)[:, :, :3] * 255).astype(np.uint8)
    rgb = phasma.figure(img, log=True, label="column density", time=d["time"])
    assert rgb.shape == written.shape
    assert np.array_equal(rgb, written)


@pytest.mark.parametrize(
    "sets, python",
    [
        (["plane=\"xz\"", "rotation=[30,20,10]", "pixels=[64,64]"],
         dict(kind="column", plane="xz", rotation=(30, 20, 10), pixels=64)),
        (["type=\"projection\"", "quantity=\"u\"", "pixels=[64,48]",
          "extent=[-0.3,0.3,-0.1,0.1]"],
         dict(kind="project", quantity="u", pixels=(64, 48), extent=(-0.3, 0.3, -0.1, 0.1))),
        (["type=\"projection\"", "quantity=\"vx\"", "weighting=\"normalised\"", "pixels=[64,64]"],
         dict(kind="project", quantity="vx", weighting="normalised", pixels=64)),
        (["type=\"slice\"", "slice_z=0.05", "pixels=[64,64]"],
         dict(kind="slice", z_slice=0.05, pixels=64)),
        (["type=\"slice\"", "quantity=\"pressure\"", "normalised=true", "pixels=[64,64]"],
         dict(kind="slice", quantity="pressure", normalise=True, pixels=64)),
    ],
)
def test_projections_and_slices_match_the_cli(cli, dumps, tmp_path, sets, python):
    dump = dumps / "sod_nx32_00020"
    grid, _ = cli_grid(cli, tmp_path, dump, *sets)
    d = phasma.read(dump)
    kind = python.pop("kind")
    args = (d["x"], d["y"], d["z"], d["m"], d["h"])
    q = python.pop("quantity", None)
    if kind == "column":
        img = phasma.column_density(*args, kernel=d["kernel"], **python)
    elif kind == "project":
        img = phasma.project(*args, d[q], rho=d["rho"], kernel=d["kernel"], **python)
    else:
        quantity = None if q is None else d[q]
        img = phasma.slice(*args, quantity, rho=d["rho"], kernel=d["kernel"], **python)
    assert np.array_equal(np.asarray(img), grid)


def test_a_phasma_snapshot_matches_the_cli(cli, tmp_path):
    # A run's own snapshot (3D, not periodic: no images at the edges).
    out = tmp_path / "run"
    phasma.run("polytrope", out=out, set={
        "setup.n": 12, "setup.relax_time": 0.0, "time.t_end": 0.01,
        "output.render_every": 0.0, "output.movie": False, "output.energy_plot": False})
    snap = sorted(out.glob("polytrope_*.h5"))[-1]
    frames = tmp_path / "frames"
    frames.mkdir()
    grid, _ = cli_grid(cli, frames, snap, "pixels=[72,72]")
    d = phasma.read(snap)
    assert d["format"] == "phasma" and d["dimension"] == 3
    img = phasma.column_density(d["x"], d["y"], d["z"], d["m"], d["h"], pixels=72,
                                kernel=d["kernel"])
    assert np.array_equal(np.asarray(img), grid)
