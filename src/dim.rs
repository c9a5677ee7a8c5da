//! The dimension of a scene: one code path generic over the vector type.
//!
//! The solver is written once against [`Vector`], implemented for [`V1`] (1D, a newtype over f64),
//! glam's `DVec2` (2D) and `DVec3` (3D). The scene picks the dimension at run time and the step
//! is monomorphised for it, so 1D runs pay for nothing of 3D.

use glam::{DVec2, DVec3};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Index, IndexMut, Mul, MulAssign, Neg, Sub, SubAssign};

/// A position, velocity or acceleration in `DIM` dimensions (f64 components).
pub trait Vector:
    Copy
    + Clone
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + Index<usize, Output = f64>
    + IndexMut<usize, Output = f64>
{
    /// Number of spatial dimensions.
    const DIM: usize;
    const ZERO: Self;

    fn splat(v: f64) -> Self;
    fn dot(self, other: Self) -> f64;
    #[inline(always)]
    fn length_squared(self) -> f64 {
        self.dot(self)
    }
    #[inline(always)]
    fn length(self) -> f64 {
        self.length_squared().sqrt()
    }
    fn min_elem(self, other: Self) -> Self;
    fn max_elem(self, other: Self) -> Self;
    fn abs(self) -> Self;
    /// The cross product of the two vectors embedded in 3D (z-only in 2D, zero in 1D): curl v and
    /// angular momentum live in 3D for every dimension.
    fn cross3(self, other: Self) -> DVec3;
    /// The vector embedded in 3D (missing components zero).
    fn to_dvec3(self) -> DVec3;
}

/// A 1D vector: a single f64 behind the same interface as glam's vectors.
#[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
#[repr(transparent)]
pub struct V1(pub f64);

impl Add for V1 {
    type Output = V1;
    #[inline(always)]
    fn add(self, o: V1) -> V1 {
        V1(self.0 + o.0)
    }
}
impl Sub for V1 {
    type Output = V1;
    #[inline(always)]
    fn sub(self, o: V1) -> V1 {
        V1(self.0 - o.0)
    }
}
impl Neg for V1 {
    type Output = V1;
    #[inline(always)]
    fn neg(self) -> V1 {
        V1(-self.0)
    }
}
impl Mul<f64> for V1 {
    type Output = V1;
    #[inline(always)]
    fn mul(self, s: f64) -> V1 {
        V1(self.0 * s)
    }
}
impl Div<f64> for V1 {
    type Output = V1;
    #[inline(always)]
    fn div(self, s: f64) -> V1 {
        V1(self.0 / s)
    }
}
impl AddAssign for V1 {
    #[inline(always)]
    fn add_assign(&mut self, o: V1) {
        self.0 += o.0;
    }
}
impl SubAssign for V1 {
    #[inline(always)]
    fn sub_assign(&mut self, o: V1) {
        self.0 -= o.0;
    }
}
impl MulAssign<f64> for V1 {
    #[inline(always)]
    fn mul_assign(&mut self, s: f64) {
        self.0 *= s;
    }
}
impl Index<usize> for V1 {
    type Output = f64;
    #[inline(always)]
    fn index(&self, i: usize) -> &f64 {
        debug_assert_eq!(i, 0);
        &self.0
    }
}
impl IndexMut<usize> for V1 {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        debug_assert_eq!(i, 0);
        &mut self.0
    }
}

impl Vector for V1 {
    const DIM: usize = 1;
    const ZERO: Self = V1(0.0);
    #[inline(always)]
    fn splat(v: f64) -> Self {
        V1(v)
    }
    #[inline(always)]
    fn dot(self, o: Self) -> f64 {
        self.0 * o.0
    }
    #[inline(always)]
    fn min_elem(self, o: Self) -> Self {
        V1(self.0.min(o.0))
    }
    #[inline(always)]
    fn max_elem(self, o: Self) -> Self {
        V1(self.0.max(o.0))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        V1(self.0.abs())
    }
    #[inline(always)]
    fn cross3(self, _o: Self) -> DVec3 {
        DVec3::ZERO
    }
    #[inline(always)]
    fn to_dvec3(self) -> DVec3 {
        DVec3::new(self.0, 0.0, 0.0)
    }
}

/// glam's vectors already have every operation; only the dimension-specific embedding differs.
macro_rules! glam_vector {
    ($t:ty, $dim:expr, cross3: |$a:ident, $b:ident| $cross:expr, to_dvec3: |$v:ident| $to3:expr) => {
        impl Vector for $t {
            const DIM: usize = $dim;
            const ZERO: Self = <$t>::ZERO;
            #[inline(always)]
            fn splat(v: f64) -> Self {
                <$t>::splat(v)
            }
            #[inline(always)]
            fn dot(self, o: Self) -> f64 {
                <$t>::dot(self, o)
            }
            #[inline(always)]
            fn min_elem(self, o: Self) -> Self {
                self.min(o)
            }
            #[inline(always)]
            fn max_elem(self, o: Self) -> Self {
                self.max(o)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn cross3(self, o: Self) -> DVec3 {
                let ($a, $b) = (self, o);
                $cross
            }
            #[inline(always)]
            fn to_dvec3(self) -> DVec3 {
                let $v = self;
                $to3
            }
        }
    };
}

glam_vector!(DVec2, 2, cross3: |a, b| DVec3::new(0.0, 0.0, a.x * b.y - a.y * b.x), to_dvec3: |v| v.extend(0.0));
glam_vector!(DVec3, 3, cross3: |a, b| a.cross(b), to_dvec3: |v| v);

/// h^d for the dimension of `V`, without a general `powi`.
#[inline(always)]
pub fn pow_dim<V: Vector>(h: f64) -> f64 {
    match V::DIM {
        1 => h,
        2 => h * h,
        _ => h * h * h,
    }
}

/// The scene's dimension, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    One,
    Two,
    Three,
}

impl Dimension {
    pub fn from_usize(d: usize) -> Option<Self> {
        match d {
            1 => Some(Dimension::One),
            2 => Some(Dimension::Two),
            3 => Some(Dimension::Three),
            _ => None,
        }
    }
    pub fn as_usize(self) -> usize {
        match self {
            Dimension::One => 1,
            Dimension::Two => 2,
            Dimension::Three => 3,
        }
    }
}

/// A Vector from the first components of a DVec3 (the point-mass forces are computed in 3D).
#[inline(always)]
pub fn from_dvec3<V: Vector>(d: glam::DVec3) -> V {
    let mut v = V::ZERO;
    for k in 0..V::DIM {
        v[k] = d[k];
    }
    v
}
