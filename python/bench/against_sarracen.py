"""phasma (Python) against sarracen on the same particles, same machine, one run, alternating.

    python python/bench/against_sarracen.py [--sizes 1e5,1e6] [--pixels 512,1024] [--runs 5]

The data are issue 27's Plummer sphere: a = 1, truncated at 5a, equal masses (total 1),
h = 1.2 (m/ρ)^(1/3) with ρ from the distance to the 32nd neighbour, viewed over ±6.5a, cubic
kernel, column density. Both on 2 threads (NUMBA_NUM_THREADS is set before sarracen loads).
sarracen is called through its public API (`interpolate_3d_proj`), as a notebook user calls it.
Prints a Markdown table: medians of `--runs` timed calls after one untimed warm-up call, and
the fraction of the mass inside the view that each image holds.
"""

import argparse
import os
import statistics
import sys
import time

THREADS = 2
os.environ.setdefault("NUMBA_NUM_THREADS", str(THREADS))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

import phasma  # noqa: E402
import sarracen  # noqa: E402
from sarracen.interpolate import interpolate_3d_proj  # noqa: E402

HALF = 6.5


def plummer(n, seed=42):
    rng = np.random.default_rng(seed)
    r = np.empty(0)
    while r.size < n:
        u = rng.uniform(size=2 * n)
        cand = 1.0 / np.sqrt(u ** (-2.0 / 3.0) - 1.0)
        r = np.concatenate([r, cand[cand < 5.0]])
    r = r[:n]
    cos_t = rng.uniform(-1, 1, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    sin_t = np.sqrt(1 - cos_t**2)
    x, y, z = r * sin_t * np.cos(phi), r * sin_t * np.sin(phi), r * cos_t
    m = np.full(n, 1.0 / n)
    pos = np.column_stack([x, y, z])
    d32 = cKDTree(pos).query(pos, k=33, workers=THREADS)[0][:, 32]
    rho = 32 * m / (4.0 / 3.0 * np.pi * d32**3)  # as the Rust benchmark (render/benches/plummer.rs)
    h = 1.2 * (m / rho) ** (1.0 / 3.0)
    rho_h = m * (1.2 / h) ** 3  # ρ consistent with h, as SPH defines it
    return x, y, z, m, h, rho_h


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1e5,1e6")
    ap.add_argument("--pixels", default="512,1024")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--exact-sarracen", default="1e5:512",
                    help="sarracen exact cases N:pixels (slow: minutes each), comma-separated")
    args = ap.parse_args()
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    pixels = [int(p) for p in args.pixels.split(",")]
    exact_sarracen = {(int(float(c.split(":")[0])), int(c.split(":")[1]))
                      for c in args.exact_sarracen.split(",") if c}
    print(f"phasma {phasma.__version__}, sarracen {sarracen.__version__}, numpy {np.__version__}, "
          f"{THREADS} threads, python {sys.version.split()[0]}")
    print()
    print("| particles | pixels | mode | phasma [s] | sarracen [s] | sarracen ÷ phasma | "
          "mass in image: phasma, sarracen |")
    print("|---|---|---|---|---|---|---|")
    for n in sizes:
        x, y, z, m, h, rho = plummer(n)
        inside = m[(np.abs(x) < HALF) & (np.abs(y) < HALF)].sum()
        sdf = sarracen.SarracenDataFrame(pd.DataFrame({"x": x, "y": y, "z": z, "h": h, "rho": rho}),
                                         params={"mass": 1.0 / n, "hfact": 1.2})
        for npix in pixels:
            area = (2 * HALF / npix) ** 2
            for exact in (False, True):
                def ours():
                    return phasma.column_density(x, y, z, m, h, extent=(-HALF, HALF, -HALF, HALF),
                                                 pixels=npix, kernel="cubic", exact=exact,
                                                 threads=THREADS)

                def theirs():
                    return interpolate_3d_proj(sdf, "rho", x="x", y="y", x_pixels=npix,
                                               y_pixels=npix, xlim=(-HALF, HALF),
                                               ylim=(-HALF, HALF), exact=exact, backend="cpu",
                                               dens_weight=False, normalize=False)

                skip = exact and (n, npix) not in exact_sarracen
                ours()
                if not exact:
                    theirs()  # warm-up: numba compiles (the exact case takes minutes: no warm-up)
                t_ours, t_theirs, img, sar = [], [], None, None
                # Alternating, one call of each per round.
                for _ in range(args.runs if not exact else (1 if not skip else args.runs)):
                    t = time.perf_counter()
                    img = ours()
                    t_ours.append(time.perf_counter() - t)
                    if not skip:
                        t = time.perf_counter()
                        sar = theirs()
                        t_theirs.append(time.perf_counter() - t)
                if skip:
                    print(f"| {n:.0e} | {npix}² | exact | {statistics.median(t_ours):.3f} | "
                          f"(not run) | | {img.sum() * area / inside:.9f}, |", flush=True)
                    continue
                mo, ms = statistics.median(t_ours), statistics.median(t_theirs)
                print(f"| {n:.0e} | {npix}² | {'exact' if exact else 'fast'} | {mo:.3f} | {ms:.3f} | "
                      f"{ms / mo:.1f} | {img.sum() * area / inside:.9f}, "
                      f"{np.asarray(sar).sum() * area / inside:.9f} |", flush=True)
    # The cost of a small render called in a loop (a notebook user's pattern).
    x, y, z, m, h, rho = plummer(1000, seed=7)
    sdf = sarracen.SarracenDataFrame(pd.DataFrame({"x": x, "y": y, "z": z, "h": h, "rho": rho}),
                                     params={"mass": 1e-3, "hfact": 1.2})
    loops = {"phasma": 50, "sarracen": 3}

    def small_ours():
        phasma.column_density(x, y, z, m, h, extent=(-HALF, HALF, -HALF, HALF), pixels=64)

    def small_theirs():
        interpolate_3d_proj(sdf, "rho", x="x", y="y", x_pixels=64, y_pixels=64,
                            xlim=(-HALF, HALF), ylim=(-HALF, HALF), backend="cpu",
                            dens_weight=False, normalize=False)

    for name, f in (("phasma", small_ours), ("sarracen", small_theirs)):
        f()
        t = time.perf_counter()
        for _ in range(loops[name]):
            f()
        print(f"\nsmall render (10³ particles, 64², {loops[name]} calls in a loop): {name} "
              f"{(time.perf_counter() - t) / loops[name] * 1e3:.3f} ms per call")


if __name__ == "__main__":
    main()
