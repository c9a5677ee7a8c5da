//! Particle arrays kept on the device between renders, in chunks, uploading only what changed.
//!
//! Each chunk is one storage buffer of ten f32 segments: x, y, z as (hi, lo) pairs about the
//! data's centre, then h, m, ρ and the quantity, each scaled by a power of two so that its
//! largest magnitude is below 1 (exact, and safe from f32 overflow whatever the units). Every
//! render fingerprints each array it needs, chunk by chunk (a 64-bit hash of the f64 bits, in
//! parallel), and rewrites only the segments whose fingerprint, centre or scale changed: a new
//! view of the same data uploads nothing, a new quantity uploads one segment.

use super::{in_threads, in_threads_mut};
use crate::particles::Particles;

/// The arrays a render needs beyond x, y, h and m.
#[derive(Clone, Copy, Debug)]
pub(super) struct Wanted {
    pub z: bool,
    pub rho: bool,
    pub a: bool,
}

/// The powers of two the stored h, m, ρ and quantity are divided by.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Exponents {
    pub h: i32,
    pub m: i32,
    pub rho: i32,
    pub a: i32,
}

pub(super) struct Chunk {
    pub buf: wgpu::Buffer,
    /// Particles the buffer has room for (the segment stride).
    pub cap: usize,
    /// Particles in it now.
    pub len: usize,
    /// Per array: (fingerprint of this chunk's values, centre or exponent) as stored.
    keys: [Option<(u64, u64)>; SLOTS],
}

const SLOTS: usize = 7;
const SEGMENTS: usize = 10;

#[derive(Clone, Copy)]
enum Slot {
    X,
    Y,
    Z,
    H,
    M,
    Rho,
    A,
}

impl Slot {
    fn index(self) -> usize {
        self as usize
    }
    /// First segment (positions have two: hi and lo).
    fn segment(self) -> usize {
        match self {
            Slot::X => 0,
            Slot::Y => 2,
            Slot::Z => 4,
            Slot::H => 6,
            Slot::M => 7,
            Slot::Rho => 8,
            Slot::A => 9,
        }
    }
    fn is_position(self) -> bool {
        matches!(self, Slot::X | Slot::Y | Slot::Z)
    }
}

pub(super) struct Store {
    chunk_cap: usize,
    chunks: Vec<Chunk>,
    centre: [f64; 3],
    ex: Exponents,
}

/// Particles per chunk: what one binding of ten f32 segments holds (a multiple of 256), or less
/// if asked.
pub(super) fn chunk_capacity(max_binding: u64, asked: Option<usize>) -> usize {
    let fit = ((max_binding / (SEGMENTS as u64 * 4)) as usize / 256 * 256).max(256);
    asked.map_or(fit, |a| a.clamp(1, fit))
}

impl Store {
    pub fn new(chunk_cap: usize) -> Store {
        Store {
            chunk_cap,
            chunks: Vec::new(),
            centre: [0.0; 3],
            ex: Exponents::default(),
        }
    }

    pub fn chunk_capacity(&self) -> usize {
        self.chunk_cap
    }

    pub fn chunks(&self) -> &[Chunk] {
        &self.chunks
    }

    pub fn centre(&self) -> [f64; 3] {
        self.centre
    }

    pub fn exponents(&self) -> Exponents {
        self.ex
    }

    /// Brings the device copy of `p` (and `a`) up to date; returns the bytes uploaded.
    pub fn sync(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        p: &Particles,
        a: Option<&[f64]>,
        want: Wanted,
    ) -> Result<u64, String> {
        let n = p.len();
        let c = self.chunk_cap;
        let nchunks = n.div_ceil(c);
        self.chunks.truncate(nchunks);
        for k in 0..nchunks {
            let len = (n - k * c).min(c);
            if self.chunks.get(k).is_none_or(|ch| ch.cap < len) {
                // Room for some growth (particles added between frames) without reallocating.
                let cap = if nchunks > 1 {
                    c
                } else {
                    len.next_multiple_of(4096).min(c)
                };
                let buf = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("particles"),
                    size: (SEGMENTS * cap * 4) as u64,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let chunk = Chunk {
                    buf,
                    cap,
                    len,
                    keys: [None; SLOTS],
                };
                if k < self.chunks.len() {
                    self.chunks[k] = chunk;
                } else {
                    self.chunks.push(chunk);
                }
            }
            self.chunks[k].len = len;
        }
        let mut arrays: Vec<(Slot, &[f64])> = vec![(Slot::X, p.x), (Slot::Y, p.y)];
        if want.z {
            arrays.push((Slot::Z, p.z));
        } else {
            // 2D data lie in the plane z = 0.
            self.centre[2] = 0.0;
        }
        arrays.push((Slot::H, p.h));
        arrays.push((Slot::M, p.mass));
        if want.rho {
            arrays.push((Slot::Rho, p.rho));
        }
        if let (true, Some(a)) = (want.a, a) {
            arrays.push((Slot::A, a));
        }
        let mut bytes = 0u64;
        for (slot, values) in arrays {
            let stats: Vec<Stats> = (0..nchunks)
                .map(|k| scan(&values[k * c..(k * c + self.chunks[k].len)]))
                .collect();
            let (lo, hi, big) = stats.iter().fold(
                (f64::INFINITY, f64::NEG_INFINITY, 0f64),
                |(lo, hi, big), s| (lo.min(s.min), hi.max(s.max), big.max(s.max_abs)),
            );
            let meta = if slot.is_position() {
                let centre = if lo <= hi { 0.5 * (lo + hi) } else { 0.0 };
                self.centre[slot.index()] = centre;
                centre.to_bits()
            } else {
                let e = exponent(big);
                match slot {
                    Slot::H => self.ex.h = e,
                    Slot::M => self.ex.m = e,
                    Slot::Rho => self.ex.rho = e,
                    _ => self.ex.a = e,
                }
                e as u64
            };
            for (k, st) in stats.iter().enumerate() {
                let key = Some((st.hash, meta));
                let ch = &mut self.chunks[k];
                if ch.keys[slot.index()] == key {
                    continue;
                }
                let part = &values[k * c..k * c + ch.len];
                let offset = |seg: usize| (seg * ch.cap * 4) as u64;
                if slot.is_position() {
                    let centre = f64::from_bits(meta);
                    let mut h = vec![0f32; part.len()];
                    let mut l = vec![0f32; part.len()];
                    in_threads_mut(&mut h, BLOCK, |first, out| {
                        for (o, &v) in out.iter_mut().zip(&part[first..]) {
                            *o = (v - centre) as f32;
                        }
                    });
                    in_threads_mut(&mut l, BLOCK, |first, out| {
                        for ((o, &v), &hi) in out.iter_mut().zip(&part[first..]).zip(&h[first..]) {
                            *o = ((v - centre) - hi as f64) as f32;
                        }
                    });
                    queue.write_buffer(&ch.buf, offset(slot.segment()), bytemuck::cast_slice(&h));
                    queue.write_buffer(
                        &ch.buf,
                        offset(slot.segment() + 1),
                        bytemuck::cast_slice(&l),
                    );
                    bytes += 8 * part.len() as u64;
                } else {
                    let scale = 2f64.powi(-(meta as i32));
                    let mut v = vec![0f32; part.len()];
                    in_threads_mut(&mut v, BLOCK, |first, out| {
                        for (o, &x) in out.iter_mut().zip(&part[first..]) {
                            *o = (x * scale) as f32;
                        }
                    });
                    queue.write_buffer(&ch.buf, offset(slot.segment()), bytemuck::cast_slice(&v));
                    bytes += 4 * part.len() as u64;
                }
                ch.keys[slot.index()] = key;
            }
        }
        Ok(bytes)
    }
}

/// The least e with |x| < 2^e for the largest |x| (0 for none).
fn exponent(max_abs: f64) -> i32 {
    if max_abs > 0.0 && max_abs.is_finite() {
        let mut e = max_abs.log2().floor() as i32 + 1;
        while max_abs >= 2f64.powi(e) {
            e += 1;
        }
        while e > -1074 && max_abs < 2f64.powi(e - 1) {
            e -= 1;
        }
        e
    } else {
        0
    }
}

struct Stats {
    hash: u64,
    min: f64,
    max: f64,
    max_abs: f64,
}

const BLOCK: usize = 1 << 14;

/// Fingerprint and range of one chunk of an array, in parallel over fixed blocks (so the result
/// does not depend on the number of threads).
fn scan(v: &[f64]) -> Stats {
    let blocks: Vec<Stats> = in_threads(v.len(), BLOCK, |r| {
        let b = &v[r];
        {
            let mut lanes = [0x9e37_79b9_7f4a_7c15u64, 1, 2, 3];
            let (mut lo, mut hi, mut big) = (f64::INFINITY, f64::NEG_INFINITY, 0f64);
            for (k, &x) in b.iter().enumerate() {
                let l = &mut lanes[k & 3];
                *l = (*l ^ x.to_bits())
                    .wrapping_mul(0x0100_0000_01b3)
                    .rotate_left(23);
                lo = lo.min(x);
                hi = hi.max(x);
                big = big.max(x.abs());
            }
            Stats {
                hash: lanes.iter().fold(b.len() as u64, |h, &l| mix(h ^ l)),
                min: lo,
                max: hi,
                max_abs: big,
            }
        }
    });
    blocks.iter().fold(
        Stats {
            hash: mix(v.len() as u64),
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            max_abs: 0.0,
        },
        |acc, b| Stats {
            hash: mix(acc.hash ^ b.hash),
            min: acc.min.min(b.min),
            max: acc.max.max(b.max),
            max_abs: acc.max_abs.max(b.max_abs),
        },
    )
}

/// SplitMix64's finaliser.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponents_bound_the_largest_value() {
        for x in [1.0, 0.75, 0.5, 3.0e-30, 7.0e30, 1024.0, 1023.9] {
            let e = exponent(x);
            assert!(x < 2f64.powi(e) && x >= 2f64.powi(e - 1), "{x}: {e}");
        }
        assert_eq!(exponent(0.0), 0);
    }

    #[test]
    fn fingerprints_see_any_change() {
        let a: Vec<f64> = (0..50_000).map(|k| (k as f64).sin()).collect();
        let mut b = a.clone();
        b[31_337] = f64::from_bits(b[31_337].to_bits() ^ 1);
        let mut c = a.clone();
        c.swap(10, 11);
        let h = |v: &[f64]| scan(v).hash;
        assert_eq!(h(&a), h(&a.clone()));
        assert_ne!(h(&a), h(&b));
        assert_ne!(h(&a), h(&c));
        assert_ne!(h(&a[..49_999]), h(&a));
    }
}
