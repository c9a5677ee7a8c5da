//! The PHANTOM dump reader against the real dumps in tests/data/phantom-dumps (values from its
//! README), and its errors on damaged files.

use phasma::input::phantom::Dump;
use std::path::{Path, PathBuf};

fn dump_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/phantom-dumps")
        .join(name)
}

struct Expected {
    file: &'static str,
    full: bool,
    time: f64,
    counts: &'static [(i64, usize)],
    total_mass: f64,
    first: [f64; 4],
    last: [f64; 4],
}

const EXPECTED: &[Expected] = &[
    Expected {
        file: "sod_nx32_00020",
        full: true,
        time: 0.20000000000000023,
        counts: &[(1, 16416), (3, 4320)],
        total_mass: 0.055933251246201514,
        first: [
            -0.49609375,
            -0.1601244887205603,
            -0.14671422938545076,
            0.01617150940001011,
        ],
        last: [
            0.4921875,
            0.15786921423153832,
            0.1403353498469529,
            0.03234301880002022,
        ],
    },
    Expected {
        file: "sedov_n10560_00000",
        full: true,
        time: 0.0,
        counts: &[(1, 10560)],
        total_mass: 0.9758073580374358,
        first: [
            -0.4875,
            -0.49041968888550597,
            -0.46948553403344245,
            0.05428650975227356,
        ],
        last: [
            0.4875000000000001,
            0.490419688885506,
            0.46948553403344234,
            0.05428650975227356,
        ],
    },
    Expected {
        file: "dustywave_00010",
        full: true,
        time: 0.10000000000000023,
        counts: &[(1, 9216), (7, 9216)],
        total_mass: 0.04971844555217912,
        first: [
            -0.49609507779241846,
            -0.07893460711576915,
            -0.07016767492347645,
            0.013921050354838371,
        ],
        last: [
            0.49609197837344216,
            0.07893460711576916,
            0.07016767492347645,
            0.013921071775257587,
        ],
    },
    Expected {
        file: "dustywave_00005_small",
        full: false,
        time: 0.05,
        counts: &[(1, 9216), (7, 9216)],
        total_mass: 0.04971844,
        first: [-0.49609402, -0.07893461, -0.070167676, 0.013920913450419903],
        last: [0.49609324, 0.07893461, 0.070167676, 0.013920935802161694],
    },
];

#[test]
fn every_shared_dump_reads_with_the_counts_time_units_mass_and_particles_of_its_readme() {
    for e in EXPECTED {
        let d = Dump::read(&dump_path(e.file)).unwrap_or_else(|err| panic!("{err}"));
        let single = !e.full;
        // Small dumps store reals as real*4: compare at that precision.
        let tol = |x: f64| {
            if single {
                1e-7 * x.abs().max(1e-3)
            } else {
                0.0
            }
        };
        assert_eq!(d.full, e.full, "{}", e.file);
        assert_eq!(d.default_real, if e.full { 8 } else { 4 }, "{}", e.file);
        assert!(!d.big_endian);
        let t = d.time().unwrap();
        assert!(
            (t - e.time).abs() <= tol(e.time).max(if single { 1e-8 } else { 0.0 }),
            "{}: time {t}",
            e.file
        );
        assert_eq!(d.units(), (1.0, 1.0, 1.0), "{}", e.file);
        let itype = d.itype().unwrap();
        let n: usize = e.counts.iter().map(|c| c.1).sum();
        assert_eq!(itype.len(), n, "{}", e.file);
        for &(t, count) in e.counts {
            assert_eq!(
                itype.iter().filter(|&&i| i == t).count(),
                count,
                "{} type {t}",
                e.file
            );
            assert_eq!(
                d.npartoftype()[(t - 1) as usize],
                count as i64,
                "{} npartoftype",
                e.file
            );
        }
        let mass: f64 = d.masses().unwrap().iter().sum();
        let mass_tol = if single {
            1e-6 * e.total_mass
        } else {
            1e-12 * e.total_mass
        };
        assert!(
            (mass - e.total_mass).abs() <= mass_tol,
            "{}: mass {mass}",
            e.file
        );
        let (x, y, z, h) = (
            d.array("x").unwrap(),
            d.array("y").unwrap(),
            d.array("z").unwrap(),
            d.array("h").unwrap(),
        );
        for (k, want) in [(0, e.first), (n - 1, e.last)] {
            let got = [x[k], y[k], z[k], h[k]];
            for c in 0..4 {
                let ok = if single && c < 3 {
                    (got[c] as f32) == (want[c] as f32)
                } else {
                    got[c] == want[c]
                };
                assert!(
                    ok,
                    "{} particle {}: {got:?} against {want:?}",
                    e.file,
                    k + 1
                );
            }
        }
        // ρ = m (hfact/h)³, as SPLASH computes it.
        let rho = d.densities().unwrap();
        let hfact = d.real("hfact").unwrap();
        let m0 = d.masses().unwrap()[0];
        assert!((rho[0] / (m0 * (hfact / h[0]).powi(3)) - 1.0).abs() < 1e-15);
    }
}

#[test]
fn a_truncated_dump_names_the_offset_and_what_was_expected() {
    let bytes = std::fs::read(dump_path("sod_nx32_00020")).unwrap();
    let path = Path::new("sod_truncated");
    let cut = &bytes[..bytes.len() - 1000];
    // The 'divv' tag record starts at byte 1516256 (raw_sod_nx32_00020.txt lists the offsets);
    // its values would need 4 × 20736 bytes after the 24 of the tag record.
    let e = Dump::parse(path, cut).unwrap_err().to_string();
    assert_eq!(
        e,
        "sod_truncated: byte 1516256: array 'divv' of block 1: 20736 values of real*4 need 82944 bytes but only 81952 remain: the file is truncated"
    );
    // Cut after the header's first count (22 int values at byte 140): a truncation, said so
    // (it used to be "absurd count 22").
    let e = Dump::parse(path, &bytes[..200]).unwrap_err().to_string();
    assert!(
        e.starts_with("sod_truncated: byte 140: 22 header values of int need 352 bytes")
            && e.contains("the file is truncated"),
        "{e}"
    );
    // Cut inside the header.
    let e = Dump::parse(path, &bytes[..150]).unwrap_err().to_string();
    assert!(
        e.starts_with("sod_truncated: byte 140: the record of the header's int count claims"),
        "{e}"
    );
}

#[test]
fn a_corrupted_record_marker_is_named() {
    let mut bytes = std::fs::read(dump_path("sod_nx32_00020")).unwrap();
    // The closing marker of the file identifier record (opening at byte 32, 100 bytes).
    bytes[32 + 4 + 100] ^= 0xff;
    let e = Dump::parse(Path::new("sod_bad_marker"), &bytes)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "sod_bad_marker: byte 136: wrong record marker closing the record of the file identifier: expected 100 (the opening marker at byte 32), found 155"
    );
    let e = Dump::parse(Path::new("not_a_dump"), b"hello world, this is not a dump")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("not_a_dump: byte 0: not a PHANTOM dump"),
        "{e}"
    );
}

#[test]
fn a_big_endian_copy_reads_the_same() {
    // Re-encode the small dump record by record in big-endian order.
    let bytes = std::fs::read(dump_path("dustywave_00005_small")).unwrap();
    let little = Dump::parse(Path::new("le"), &bytes).unwrap();
    let big = to_big_endian(&bytes, &little);
    let d = Dump::parse(Path::new("be"), &big).unwrap();
    assert!(d.big_endian);
    assert_eq!(d.header, little.header);
    assert_eq!(d.blocks, little.blocks);
}

/// Swaps every marker and every value of a little-endian dump, using the parsed dump to know
/// the size of each record's items.
fn to_big_endian(bytes: &[u8], d: &Dump) -> Vec<u8> {
    // Item size of each record in file order.
    let mut sizes: Vec<usize> = vec![0, 1]; // magic (mixed, handled below), file id (chars)
    let real = d.default_real;
    let type_sizes = [4, 1, 2, 4, 8, real, 4, 8];
    // Header counts per type, re-derived by walking the records as the reader does.
    let mut out = Vec::with_capacity(bytes.len());
    let mut pos = 0;
    let mut records = Vec::new();
    while pos + 4 <= bytes.len() {
        let len = u32::from_le_bytes(bytes[pos..pos + 4].try_into().unwrap()) as usize;
        records.push((pos + 4, len));
        pos += len + 8;
    }
    // Walk the structure to assign sizes: header = 8 × (count [, tags, values]).
    let mut k = 2;
    for ts in type_sizes {
        sizes.push(4);
        let (at, _) = records[k];
        let n = i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        k += 1;
        if n > 0 {
            sizes.push(1);
            sizes.push(ts);
            k += 2;
        }
    }
    sizes.push(4); // number of blocks
    k += 1;
    // Block headers (an i64 and 8 × i32): marked 0, handled below.
    sizes.extend(std::iter::repeat_n(0, d.blocks.len()));
    k += d.blocks.len();
    for block in &d.blocks {
        for a in &block.arrays {
            sizes.push(1);
            sizes.push(match a.values.type_name() {
                "int*1" => 1,
                "int*2" => 2,
                "int*4" => 4,
                "int*8" => 8,
                "real*4" => 4,
                _ => 8,
            });
            k += 2;
        }
    }
    assert_eq!(k, records.len());
    for (r, &(at, len)) in records.iter().enumerate() {
        out.extend_from_slice(&(len as u32).to_be_bytes());
        let payload = &bytes[at..at + len];
        let mut swapped = payload.to_vec();
        let swap = |s: &mut [u8], size: usize| {
            if size > 1 {
                for c in s.chunks_exact_mut(size) {
                    c.reverse();
                }
            }
        };
        match r {
            0 => {
                // int, real, int, int, int
                swap(&mut swapped[..4], 4);
                swap(&mut swapped[4..4 + real], real);
                swap(&mut swapped[4 + real..], 4);
            }
            _ if sizes[r] == 0 => {
                swap(&mut swapped[..8], 8);
                swap(&mut swapped[8..], 4);
            }
            _ => swap(&mut swapped, sizes[r]),
        }
        out.extend_from_slice(&swapped);
        out.extend_from_slice(&(len as u32).to_be_bytes());
    }
    out
}

#[test]
fn thousands_of_damaged_dumps_give_errors_never_panics() {
    // A seeded xorshift drives the damage: bit flips, overwritten markers and counts, and cuts,
    // on each real dump. (The cargo-fuzz target in fuzz/ explores further.)
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for name in ["dustywave_00005_small", "sedov_n10560_00000"] {
        let original = std::fs::read(dump_path(name)).unwrap();
        for _ in 0..400 {
            let mut bytes = original.clone();
            match next() % 4 {
                0 => {
                    for _ in 0..1 + next() % 8 {
                        let i = (next() as usize) % bytes.len();
                        bytes[i] ^= 1 << (next() % 8);
                    }
                }
                1 => {
                    // A 4-byte field in the first 4 kB (markers, counts, tags) set to garbage.
                    let i = (next() as usize) % 4096.min(bytes.len() - 4);
                    bytes[i..i + 4].copy_from_slice(&(next() as u32).to_le_bytes());
                }
                2 => bytes.truncate((next() as usize) % bytes.len()),
                _ => {
                    let i = (next() as usize) % 4096.min(bytes.len() - 4);
                    bytes[i..i + 4].copy_from_slice(&[0xff, 0xff, 0xff, 0x7f]);
                }
            }
            // Either a dump or an error: what matters is that it returns.
            if let Ok(d) = Dump::parse(Path::new(name), &bytes) {
                let _ = d.masses();
                let _ = d.densities();
                let _ = d.npartoftype();
            }
        }
    }
}

#[test]
fn a_nan_h_in_a_dump_is_damage_named_not_a_particle_dropped() {
    let mut bytes = std::fs::read(dump_path("sod_nx32_00020")).unwrap();
    // raw_sod_nx32_00020.txt: the 'itype' tag record at byte 2176 and 'h' at 1350304; each tag
    // record is 24 bytes, then the values' opening marker (4 bytes).
    let (itype_at, h_at) = (2176 + 28, 1350304 + 28);
    let k = (0..20736).find(|&k| bytes[itype_at + k] == 1).unwrap() + 5;
    assert_eq!(bytes[itype_at + k], 1, "particle {k} is gas");
    let before = Dump::parse(Path::new("sod"), &bytes).unwrap();
    let h = f32::from_le_bytes(bytes[h_at + 4 * k..h_at + 4 * k + 4].try_into().unwrap());
    assert_eq!(
        f64::from(h),
        before.array("h").unwrap()[k],
        "the offset is h's"
    );
    bytes[h_at + 4 * k..h_at + 4 * k + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let dump = Dump::parse(Path::new("sod_nan_h"), &bytes).unwrap();
    let e = phasma::render_files::from_phantom(&dump, &[1])
        .map(|_| ())
        .unwrap_err();
    assert_eq!(
        e,
        format!(
            "sod_nan_h: particle {} (counting from 1, type gas) has h = NaN: the dump is damaged",
            k + 1
        )
    );
}

#[test]
fn a_nan_position_names_the_particle_by_its_place_in_the_file() {
    let mut bytes = std::fs::read(dump_path("sod_nx32_00020")).unwrap();
    // raw_sod_nx32_00020.txt: 'itype' at byte 2176, 'y' (real*8) at 354784.
    let (itype_at, y_at) = (2176 + 28, 354784 + 28);
    // The seventh gas particle: its index among the gas (6) is not its place in the file.
    let k = (0..20736)
        .filter(|&k| bytes[itype_at + k] == 1)
        .nth(6)
        .unwrap();
    assert!(k > 6, "boundary particles come first in this dump");
    bytes[y_at + 8 * k..y_at + 8 * k + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    let dump = Dump::parse(Path::new("sod_nan_y"), &bytes).unwrap();
    assert!(dump.array("y").unwrap()[k].is_nan(), "the offset is y's");
    let e = phasma::render_files::from_phantom(&dump, &[1])
        .map(|_| ())
        .unwrap_err();
    assert_eq!(
        e,
        format!(
            "sod_nan_y: particle {} (counting from 1, type gas) has y = NaN: the dump is damaged",
            k + 1
        )
    );
}
