"""`phasma.read` against what PHANTOM wrote (tests/data/README.md lists the values, taken from
the dumps' own headers and records) and against `phasma render --list`."""

import re

import numpy as np
import pytest

import phasma

# From tests/data/README.md: particles, total mass (Σ massoftype over particles), first and last
# particle (x, y, z, h).
DUMPS = {
    "sod_nx32_00020": (20736, 0.055933251246201514,
                       (-0.49609375, -0.1601244887205603, -0.14671422938545076, 0.01617150940001011),
                       (0.4921875, 0.15786921423153832, 0.1403353498469529, 0.03234301880002022)),
    "sedov_n10560_00000": (10560, 0.9758073580374358,
                           (-0.4875, -0.49041968888550597, -0.46948553403344245, 0.05428650975227356),
                           (0.4875000000000001, 0.490419688885506, 0.46948553403344234,
                            0.05428650975227356)),
    "dustywave_00010": (18432, 0.04971844555217912,
                        (-0.49609507779241846, -0.07893460711576915, -0.07016767492347645,
                         0.013921050354838371),
                        (0.49609197837344216, 0.07893460711576916, 0.07016767492347645,
                         0.013921071775257587)),
    "dustywave_00005_small": (18432, 0.04971844,
                              (-0.49609402, -0.07893461, -0.070167676, 0.013920913450419903),
                              (0.49609324, 0.07893461, 0.070167676, 0.013920935802161694)),
}


@pytest.mark.parametrize("name", sorted(DUMPS))
def test_phantom_dumps_read_as_phantom_wrote_them(dumps, name):
    n, mass, first, last = DUMPS[name]
    d = phasma.read(dumps / name, types="all")
    assert d["format"] == "phantom" and d["dimension"] == 3
    assert len(d["x"]) == n
    single = name.endswith("small")
    tol = 1e-6 if single else 1e-14
    assert abs(d["m"].sum() - mass) < tol * mass
    for k, key in enumerate(("x", "y", "z", "h")):
        assert abs(d[key][0] - first[k]) <= tol * max(1.0, abs(first[k]))
        assert abs(d[key][-1] - last[k]) <= tol * max(1.0, abs(last[k]))
    # ρ = m (hfact/h)³, as PHANTOM defines it.
    hfact = d["header"]["hfact"]
    assert np.allclose(d["rho"], d["m"] * (hfact / d["h"]) ** 3, rtol=1e-12)


def test_types_select_particles(dumps):
    gas = phasma.read(dumps / "dustywave_00010")
    dust = phasma.read(dumps / "dustywave_00010", types="dust")
    both = phasma.read(dumps / "dustywave_00010", types=["gas", "dust"])
    assert len(gas["x"]) == len(dust["x"]) == 9216 and len(both["x"]) == 18432
    assert set(np.unique(gas["arrays"]["itype"])) == {1}
    assert set(np.unique(dust["arrays"]["itype"])) == {7}
    with pytest.raises(ValueError, match="unknown particle type"):
        phasma.read(dumps / "dustywave_00010", types="photons")


def test_header_units_and_raw_arrays(dumps):
    d = phasma.read(dumps / "sod_nx32_00020", types="all")
    assert d["time"] == 0.20000000000000023
    assert d["kernel"] == "quintic"
    assert d["code_units"] == {"udist_cm": 1.0, "umass_g": 1.0, "utime_s": 1.0}
    assert d["units"] is None
    assert d["arrays"]["iorig"].dtype == np.int64
    assert np.array_equal(d["arrays"]["x"], d["x"])
    assert sorted(np.unique(d["arrays"]["itype"])) == [1, 3]
    # The gas alone (the default): 16416 of them, the header's npartoftype(1).
    gas = phasma.read(dumps / "sod_nx32_00020")
    assert len(gas["x"]) == 16416
    npart = d["header"]["npartoftype"]
    assert (npart[0] if isinstance(npart, list) else npart) == 16416


def test_counts_agree_with_render_list(cli, dumps):
    for name in DUMPS:
        listing = cli("render", "--list", dumps / name)
        counts = dict((t, int(c)) for c, t in re.findall(r"(\d+) (gas|dust|boundary)", listing))
        d = phasma.read(dumps / name, types="all")
        assert len(d["x"]) == sum(counts.values())


def test_a_run_snapshot_reads_back(tmp_path):
    out = tmp_path / "sod"
    summary = phasma.run("sod", out=out, set={"time.t_end": 0.02, "output.render_every": 0.0,
                                              "output.movie": False})
    snap = sorted(out.glob("sod_*.h5"))[-1]
    d = phasma.read(snap)
    assert d["format"] == "phasma" and d["dimension"] == 1
    assert "y" not in d and "z" not in d
    assert abs(d["time"] - summary["time"]) < 1e-15
    assert d["header"]["scene"] == "sod" and d["header"]["step"] == summary["steps"]
    # Equal masses: ρ_left × (half the tube) / nx_left = 1 × 0.5 / 256; away from the waves the
    # densities are the initial states, ρ = 1 (left) and 0.125 (right).
    assert np.all(d["m"] == 0.5 / 256)
    left, right = d["x"] < -0.2, (d["x"] > 0.2) & (d["x"] < 0.4)
    assert np.allclose(d["rho"][left], 1.0, rtol=1e-3)
    assert np.allclose(d["rho"][right], 0.125, rtol=1e-3)
    assert np.all(np.diff(np.sort(d["x"])) > 0)


@pytest.mark.parametrize(
    "content, words",
    [(b"", "dump|file|short|empty"), (b"\x89HDF\r\n\x1a\n" + b"\0" * 64, "HDF5")],
)
def test_damaged_files_raise_oserror_naming_the_file(tmp_path, content, words):
    bad = tmp_path / "broken_00001"
    bad.write_bytes(content)
    with pytest.raises(OSError, match="broken_00001"):
        phasma.read(bad)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing_here"):
        phasma.read(tmp_path / "nothing_here")


def test_tables_and_numpy_arrays_read_as_written(tmp_path):
    """A CSV table and a structured .npy of the same particles give the same arrays; a column of
    the table's own comes back under its name, and a 3D table without h gets h from the
    neighbours."""
    rng = np.random.default_rng(5)
    n = 400
    x, y, z = rng.normal(size=(3, n))
    m = np.full(n, 1.0 / n)
    h = 0.3 + 0.1 * rng.random(n)
    temperature = 100.0 + np.arange(n)
    csv = tmp_path / "cloud.csv"
    np.savetxt(csv, np.column_stack([x, y, z, m, h, temperature]), delimiter=",",
               header="x,y,z,m,h,temperature", comments="")
    rec = np.zeros(n, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("m", "<f8"), ("h", "<f8"),
                             ("temperature", "<f4")])
    for k, v in zip(rec.dtype.names, [x, y, z, m, h, temperature]):
        rec[k] = v
    npy = tmp_path / "cloud.npy"
    np.save(npy, rec)
    a, b = phasma.read(csv), phasma.read(npy)
    # NumPy's own archives: one array per column (stored), and the structured array (deflated).
    npz = tmp_path / "cloud.npz"
    np.savez(npz, x=x, y=y, z=z, m=m, h=h, temperature=temperature)
    packed = tmp_path / "packed.npz"
    np.savez_compressed(packed, particles=rec)
    for other in [phasma.read(npz), phasma.read(packed)]:
        for key in ["x", "y", "z", "m", "h"]:
            np.testing.assert_array_equal(other[key], b[key])
    np.testing.assert_array_equal(phasma.read(npz)["temperature"], temperature)
    for key in ["x", "y", "z", "m", "h"]:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-15)
    np.testing.assert_array_equal(a["temperature"], temperature)
    np.testing.assert_array_equal(b["temperature"], temperature.astype("<f4"))
    np.testing.assert_allclose(a["rho"], m * (1.2 / h) ** 3, rtol=1e-14)
    # Without h: found from the neighbours (positive, finite, one per particle).
    bare = tmp_path / "bare.csv"
    np.savetxt(bare, np.column_stack([x, y, z, m]), delimiter=",", header="x,y,z,m", comments="")
    c = phasma.read(bare)
    assert len(c["h"]) == n and np.all(np.isfinite(c["h"])) and np.all(c["h"] > 0)
