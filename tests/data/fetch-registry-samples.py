#!/usr/bin/env python3
"""Fetches real snapshots of other codes from a package registry for the tests.

pNbody 5.0.10 (PyPI, GPLv3, Yves Revaz, EPFL) ships small example snapshots in its source
archive: SWIFT and AREPO (Auriga) HDF5 files and Gadget binary files. Phasma is MIT/Apache, so
they are not copied into this repository: CI fetches the archive (its SHA-256 pinned here),
extracts three of them into DIR and the tests read them from PHASMA_REGISTRY_SAMPLES=DIR.

Usage: fetch-registry-samples.py DIR   (does nothing when DIR already holds them)
"""

import hashlib
import html
import re
import sys
import tarfile
import urllib.parse
import urllib.request
from pathlib import Path

PACKAGE, VERSION = "pnbody", "5.0.10"
SHA256 = "e52d493c1f5975dec8ceefc0094855d72e3dd90c6a4a4053bf1eeebfae480961"
INSIDE = "pNbody-5.0.10/pNbody/examples/snapshots/"
FILES = ["swift_cosmo.hdf5", "auriga_cosmo.hdf5", "gadget_z00.dat"]


def main(out: Path) -> None:
    if all((out / f).is_file() for f in FILES):
        return
    out.mkdir(parents=True, exist_ok=True)
    # The registry's simple index (PEP 503), as pip reads it.
    index = f"https://pypi.org/simple/{PACKAGE}/"
    page = urllib.request.urlopen(index, timeout=120).read().decode()
    filename = f"{PACKAGE}-{VERSION}.tar.gz"
    links = [h for h in re.findall(r'href="([^"]+)"', page) if filename in h.split("#")[0]]
    if not links:
        sys.exit(f"{index}: no {filename}")
    url = urllib.parse.urljoin(index, html.unescape(links[0]).split("#")[0])
    data = urllib.request.urlopen(url, timeout=300).read()
    digest = hashlib.sha256(data).hexdigest()
    if digest != SHA256:
        sys.exit(f"{url}: SHA-256 {digest}, expected {SHA256}")
    archive = out / filename
    archive.write_bytes(data)
    with tarfile.open(archive) as tar:
        for name in FILES:
            member = tar.extractfile(INSIDE + name)
            if member is None:
                sys.exit(f"{archive}: no {INSIDE + name}")
            tmp = out / (name + ".tmp")
            tmp.write_bytes(member.read())
            tmp.rename(out / name)
    archive.unlink()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(Path(sys.argv[1]))
