//! Bounded fuzzing of the readers in every test run: the fuzz targets' bodies
//! (`phasma::fuzzing`) over mutations of seed inputs for a few seconds each
//! (`PHASMA_FUZZ_SECONDS`, default 10). `fuzz/` runs the same bodies coverage-guided for longer.
//! An input that panics, or that the body reports as a bug, is saved and named.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// xorshift64*: a fixed sequence from a seed, so a failing run can be repeated.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One to four random edits of `input`: bit flips, interesting bytes, dictionary tokens
/// inserted or written over, ranges deleted or repeated, another seed's tail spliced on.
fn mutate(rng: &mut Rng, input: &[u8], seeds: &[Vec<u8>], dict: &[&[u8]]) -> Vec<u8> {
    const BYTES: &[u8] = b"\0\xff09\"[]=\n-.e,#{}";
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        let last = v.len().saturating_sub(1);
        match rng.below(7) {
            0 if !v.is_empty() => v[at.min(last)] ^= 1 << rng.below(8),
            1 if !v.is_empty() => v[at.min(last)] = BYTES[rng.below(BYTES.len())],
            2 => {
                let token = dict[rng.below(dict.len())];
                v.splice(at..at, token.iter().copied());
            }
            3 => {
                let end = (at + 1 + rng.below(32)).min(v.len());
                v.drain(at.min(end)..end);
            }
            4 => {
                let end = (at + 1 + rng.below(64)).min(v.len());
                let copy = v[at.min(end)..end].to_vec();
                v.splice(at..at, copy);
            }
            5 => {
                let other = &seeds[rng.below(seeds.len())];
                let from = rng.below(other.len() + 1);
                v.truncate(at);
                v.extend_from_slice(&other[from..]);
            }
            _ => {
                let token = dict[rng.below(dict.len())];
                let end = (at + token.len()).min(v.len());
                v.splice(at..end, token.iter().copied());
            }
        }
    }
    v.truncate(1 << 16);
    v
}

fn seconds() -> f64 {
    std::env::var("PHASMA_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0)
}

/// Runs `body` over mutants of `seeds` until the time is up; returns the inputs tried.
fn fuzz(
    name: &str,
    seeds: &[Vec<u8>],
    dict: &[&[u8]],
    body: impl Fn(&[u8]) -> Result<(), String>,
) -> usize {
    let seed = 0x5eed_0000 + name.len() as u64;
    let mut rng = Rng(seed);
    let deadline = Instant::now() + Duration::from_secs_f64(seconds());
    let mut pool: Vec<Vec<u8>> = seeds.to_vec();
    let mut tried = 0;
    while Instant::now() < deadline {
        let parent = &pool[rng.below(pool.len())];
        let input = mutate(&mut rng, parent, seeds, dict);
        let outcome = catch_unwind(AssertUnwindSafe(|| body(&input)));
        let failure = match outcome {
            Ok(Ok(())) => None,
            Ok(Err(bug)) => Some(bug),
            Err(panic) => Some(
                panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "a panic".into()),
            ),
        };
        if let Some(why) = failure {
            let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
            std::fs::create_dir_all(&dir).unwrap();
            let saved = dir.join(format!("{name}-{tried}"));
            std::fs::write(&saved, &input).unwrap();
            panic!(
                "{name}: input {tried} (seed {seed:#x}; saved as {}) failed: {why}\n{:?}",
                saved.display(),
                String::from_utf8_lossy(&input[..input.len().min(2000)])
            );
        }
        // Keep some mutants as parents, so edits accumulate beyond the seeds.
        if pool.len() < 256 && rng.below(4) == 0 {
            pool.push(input);
        }
        tried += 1;
    }
    eprintln!("fuzz {name}: {tried} inputs without a failure");
    tried
}

#[test]
fn the_scene_file_reader_survives_mutated_files_and_overrides() {
    let mut seeds: Vec<Vec<u8>> = Vec::new();
    for (name, _) in phasma::scenes::BUILT_IN {
        let mut file = phasma::scene_file::SceneFile::built_in(name).unwrap();
        let text = file.to_toml();
        seeds.push(text.clone().into_bytes());
        // With overrides before the NUL.
        let mut with_sets = b"time.t_end=0.5\noutput.render_every=0.1\n\0".to_vec();
        with_sets.extend_from_slice(text.as_bytes());
        seeds.push(with_sets);
    }
    let dict: &[&[u8]] = &[
        b"1e308",
        b"-1e308",
        b"1e-300",
        b"nan",
        b"inf",
        b"-0",
        b"0",
        b"18446744073709551616",
        b"4294967297",
        b"\"\"",
        b"[]",
        b"[[render]]",
        b"[setup]",
        b"[time]",
        b"[gravity]",
        b"[dust]",
        b"[output]",
        b"render = []",
        b"scene = \"disc\"",
        b"setup=5",
        b"\"x\" = 1",
        b"= [1, \"a\"]",
        b"{ a = 1 }",
        b"true",
        b"1979-05-27T07:32:00Z",
        b"\n",
        b"threads = ",
        b"n = ",
        b"nx = ",
        b"dimension = 3",
        b"t_end = ",
        b"dump_every = ",
        b"courant = ",
        b"kernel = \"quintic\"",
        b"quantity = \"potential\"",
        b"pixels = [100000, 100000]",
    ];
    let tried = fuzz("scene_file", &seeds, dict, phasma::fuzzing::scene_file);
    assert!(tried > 100, "only {tried} inputs in the time given");
}

#[test]
fn the_snapshot_readers_survive_edited_snapshots() {
    // Unedited, each template reads through every path, the restart's included (so the edits
    // below reach those paths).
    for t in phasma::fuzzing::templates() {
        phasma::fuzzing::read_snapshot(t).unwrap_or_else(|e| panic!("{}: {e}", t.display()));
    }
    let scratch = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-snapshot");
    std::fs::create_dir_all(&scratch).unwrap();
    // A template byte, then edits: operation, group, name, argument bytes.
    let seeds: Vec<Vec<u8>> = (0..3u8)
        .flat_map(|t| (0..8u8).map(move |op| vec![t, op, 0, op.wrapping_mul(7), 3, 1, op, 0, 2]))
        .collect();
    let dict: &[&[u8]] = &[
        &[0, 0],
        &[2, 0, 1],
        &[7, 1],
        &[4, 1, 3],
        &[6, 1, 2],
        &[1, 0, 0, 0],
    ];
    let tried = fuzz("snapshot", &seeds, dict, |data| {
        phasma::fuzzing::snapshot_edits(data, &scratch)
    });
    assert!(tried > 20, "only {tried} inputs in the time given");
}

#[test]
fn the_gadget_reader_survives_edited_snapshots() {
    // Unedited, the template reads: the gas, and every type.
    let template = phasma::fuzzing::gadget_template();
    let data = phasma::render_files::load(template, &["all".into()]).unwrap();
    assert_eq!(data.real, 140, "both files' gas and dark matter");
    let scratch = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-gadget");
    std::fs::create_dir_all(&scratch).unwrap();
    // Edits: operation, group, name, argument bytes.
    let seeds: Vec<Vec<u8>> = (0..8u8)
        .flat_map(|op| (0..3u8).map(move |g| vec![op, g, op.wrapping_mul(5), 1, 2, op, g, 3]))
        .collect();
    let dict: &[&[u8]] = &[
        &[0, 1, 0],
        &[2, 1, 3, 0],
        &[6, 0, 1, 5],
        &[7, 0, 2],
        &[1, 1, 2, 0],
    ];
    let tried = fuzz("gadget", &seeds, dict, |data| {
        phasma::fuzzing::gadget_edits(data, &scratch)
    });
    assert!(tried > 20, "only {tried} inputs in the time given");
}

#[test]
fn the_binary_readers_survive_mutated_files() {
    use crate::other_codes::{blob, write_binary, write_tipsy};
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-binary");
    std::fs::create_dir_all(&dir).unwrap();
    // Seeds: Gadget binary files of both formats and byte orders, tipsy files, PHANTOM dumps,
    // tables.
    let (gas, _) = blob(30, 1);
    let (dm, _) = blob(20, 2);
    let mut seeds = Vec::new();
    for (k, (format, big, double)) in [(1, false, false), (2, true, true), (1, true, true)]
        .into_iter()
        .enumerate()
    {
        let path = dir.join(format!("seed-gadget-{k}"));
        write_binary(
            &path,
            format,
            big,
            double,
            &gas,
            &dm,
            [30, 20, 0, 0, 0, 0],
            1,
        );
        seeds.push(std::fs::read(&path).unwrap());
    }
    for (k, (big, padded)) in [(true, true), (false, false)].into_iter().enumerate() {
        let path = dir.join(format!("seed-tipsy-{k}"));
        write_tipsy(&path, big, padded, &gas, &dm, &dm);
        seeds.push(std::fs::read(&path).unwrap());
    }
    let dumps = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/phantom-dumps");
    for name in ["sod_nx32_00020", "dustywave_00005_small"] {
        seeds.push(std::fs::read(dumps.join(name)).unwrap());
    }
    // Tables: a CSV and a structured .npy.
    seeds.push(b"x,y,z,m,h,u\n0,0,0,1,0.5,1\n1,0,0,1,0.5,2\n0,1,0,1,0.5,3\n".to_vec());
    let mut values = Vec::new();
    for v in [0.5f64, 1.5] {
        values.extend(v.to_le_bytes());
        values.extend(1.0f32.to_le_bytes());
    }
    let npy_path = dir.join("seed.npy");
    crate::other_codes::write_npy(
        &npy_path,
        "{'descr': [('x', '<f8'), ('m', '<f4')], 'fortran_order': False, 'shape': (2,), }",
        &values,
    );
    let npy = std::fs::read(&npy_path).unwrap();
    // A .npz of it, stored and deflated.
    for deflated in [false, true] {
        let npz_path = dir.join("seed.npz");
        crate::other_codes::write_npz(&npz_path, &[("particles", npy.clone())], deflated);
        seeds.push(std::fs::read(&npz_path).unwrap());
    }
    seeds.push(npy);
    // Tokens: record markers and counts in both byte orders, special reals.
    let dict: &[&[u8]] = &[
        &256u32.to_le_bytes(),
        &256u32.to_be_bytes(),
        &8u32.to_le_bytes(),
        b"HEAD",
        b"POS ",
        b"MASS",
        &u32::MAX.to_le_bytes(),
        &i32::MIN.to_be_bytes(),
        &f32::NAN.to_le_bytes(),
        &f64::INFINITY.to_be_bytes(),
        &0u32.to_le_bytes(),
        &3i32.to_be_bytes(),
        b"'shape': (",
        b"('y', '>i8'), ",
        b",nan,",
        b"1e308",
        b"PK\x03\x04",
        b"PK\x01\x02",
        &u32::MAX.to_le_bytes()[..2],
    ];
    let scratch = dir.join("scratch");
    std::fs::create_dir_all(&scratch).unwrap();
    let tried = fuzz("binary", &seeds, dict, |data| {
        phasma::fuzzing::binary_file(data, &scratch)
    });
    assert!(tried > 100, "only {tried} inputs in the time given");
}
