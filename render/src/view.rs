//! Views: where the camera looks, what part of the image plane is drawn, and on how many pixels.
//!
//! A point r in data coordinates has view coordinates r' = R (r − origin), R a rotation. The image
//! shows view x to the right and view y upwards; view z points towards the viewer (projections
//! integrate along it; slices cut the plane z' = `slice_z`). Orthographic only.

use crate::error::{RenderError, Result};
use glam::{DMat3, DQuat, DVec3, EulerRot};

/// An axis of the data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

/// The screen axes of a view, as scene files' `plane` names them (the line of sight is the third):
/// `Xy` looks down z, `Xz` shows (x, z) looking along +y, `Yz` shows (y, z) looking along −x.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    Xy,
    Xz,
    Yz,
}

impl Plane {
    /// Rotation from data to view coordinates for this plane, followed by an extra rotation by
    /// Euler angles in degrees (about z, then y, then x).
    pub fn rotation(self, euler_degrees: [f64; 3]) -> DQuat {
        let base = match self {
            Plane::Xy => DQuat::IDENTITY,
            Plane::Xz => {
                DQuat::from_mat3(&DMat3::from_cols(DVec3::X, DVec3::Z, -DVec3::Y).transpose())
            }
            Plane::Yz => {
                DQuat::from_mat3(&DMat3::from_cols(DVec3::Y, DVec3::Z, DVec3::X).transpose())
            }
        };
        let [az, ay, ax] = euler_degrees.map(f64::to_radians);
        DQuat::from_euler(EulerRot::ZYX, az, ay, ax) * base
    }
}

/// A view of the data: rotation, the rectangle of the image plane shown, the pixel grid.
#[derive(Clone, Debug)]
pub struct View {
    /// Rotation from data to view coordinates.
    pub rotation: DQuat,
    /// The data point that the rotation is about (it goes to view (0, 0, 0)).
    pub origin: DVec3,
    /// Image-plane extent in view coordinates (data units): [xmin, xmax].
    pub x_range: [f64; 2],
    /// [ymin, ymax].
    pub y_range: [f64; 2],
    /// Pixels across (x) and up (y).
    pub width: usize,
    pub height: usize,
    /// View-z of the cross-section plane (slices only).
    pub slice_z: f64,
}

impl View {
    /// Looking down the z axis (x right, y up) at [xmin, xmax] × [ymin, ymax] on width × height pixels.
    pub fn new(x_range: [f64; 2], y_range: [f64; 2], width: usize, height: usize) -> View {
        View {
            rotation: DQuat::IDENTITY,
            origin: DVec3::ZERO,
            x_range,
            y_range,
            width,
            height,
            slice_z: 0.0,
        }
    }

    /// A square view of ±half around (cx, cy) on n × n pixels.
    pub fn square(centre: [f64; 2], half: f64, n: usize) -> View {
        View::new(
            [centre[0] - half, centre[0] + half],
            [centre[1] - half, centre[1] + half],
            n,
            n,
        )
    }

    /// The view through `rotation` that frames `points`: their bounding box in view coordinates,
    /// widened to the pixel aspect ratio so that pixels stay square (a unit square about the
    /// origin when there are none).
    pub fn framing(
        rotation: DQuat,
        points: impl Iterator<Item = DVec3>,
        width: usize,
        height: usize,
    ) -> View {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in points {
            let r = rotation * p;
            lo = lo.min(r);
            hi = hi.max(r);
        }
        if lo.x > hi.x {
            (lo, hi) = (DVec3::splat(-0.5), DVec3::splat(0.5));
        }
        let (cx, cy) = (0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y));
        let (mut sx, mut sy) = ((hi.x - lo.x).max(1e-300), (hi.y - lo.y).max(1e-300));
        let aspect = height as f64 / width.max(1) as f64;
        if sy / sx < aspect {
            sy = sx * aspect;
        } else {
            sx = sy / aspect;
        }
        View::new(
            [cx - 0.5 * sx, cx + 0.5 * sx],
            [cy - 0.5 * sy, cy + 0.5 * sy],
            width,
            height,
        )
        .with_rotation(rotation)
    }

    /// Rotate the camera: view = rotation · (r − origin).
    pub fn with_rotation(mut self, rotation: DQuat) -> View {
        self.rotation = rotation;
        self
    }

    /// Rotation from Euler angles in radians (intrinsic z, then y, then x: `EulerRot::ZYX`).
    pub fn with_euler(self, z: f64, y: f64, x: f64) -> View {
        self.with_rotation(DQuat::from_euler(EulerRot::ZYX, z, y, x))
    }

    /// Look along a data axis: Z gives (x, y), Y gives (z, x)… chosen as right-handed screen axes:
    /// along X the screen shows (y, z), along Y it shows (z, x), along Z it shows (x, y).
    pub fn along(self, axis: Axis) -> View {
        let m = match axis {
            Axis::Z => DMat3::IDENTITY,
            // rows: screen x, screen y, depth (each the data axis it reads)
            Axis::X => DMat3::from_cols(DVec3::Z, DVec3::X, DVec3::Y),
            Axis::Y => DMat3::from_cols(DVec3::Y, DVec3::Z, DVec3::X),
        };
        self.with_rotation(DQuat::from_mat3(&m))
    }

    pub fn with_origin(mut self, origin: [f64; 3]) -> View {
        self.origin = DVec3::from_array(origin);
        self
    }

    /// Cross-section plane at view z = `z`.
    pub fn with_slice(mut self, z: f64) -> View {
        self.slice_z = z;
        self
    }

    /// View coordinates of a data point.
    #[inline]
    pub fn to_view(&self, r: DVec3) -> DVec3 {
        self.rotation * (r - self.origin)
    }

    /// Pixel width and height in data units.
    pub fn pixel_size(&self) -> (f64, f64) {
        (
            (self.x_range[1] - self.x_range[0]) / self.width as f64,
            (self.y_range[1] - self.y_range[0]) / self.height as f64,
        )
    }

    pub(crate) fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(RenderError::ZeroPixels {
                width: self.width,
                height: self.height,
            });
        }
        if self.width > 1 << 16 || self.height > 1 << 16 {
            return Err(RenderError::TooManyPixels {
                width: self.width,
                height: self.height,
            });
        }
        let [xmin, xmax] = self.x_range;
        let [ymin, ymax] = self.y_range;
        let ok =
            [xmin, xmax, ymin, ymax].iter().all(|v| v.is_finite()) && xmin < xmax && ymin < ymax;
        if !ok {
            return Err(RenderError::BadExtent {
                xmin,
                xmax,
                ymin,
                ymax,
            });
        }
        if !self.slice_z.is_finite() || !self.rotation.is_finite() || !self.origin.is_finite() {
            return Err(RenderError::BadOption(
                "view rotation, origin and slice offset must be finite".into(),
            ));
        }
        Ok(())
    }

    pub(crate) fn geom(&self) -> Geom {
        let (dx, dy) = self.pixel_size();
        Geom {
            xmin: self.x_range[0],
            ymin: self.y_range[0],
            dx,
            dy,
            nx: self.width,
            ny: self.height,
        }
    }
}

/// The pixel grid in view coordinates: pixel (i, j) covers [xmin + i dx, xmin + (i+1) dx] ×
/// [ymin + j dy, …], row j = 0 at the bottom.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Geom {
    pub xmin: f64,
    pub ymin: f64,
    pub dx: f64,
    pub dy: f64,
    pub nx: usize,
    pub ny: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn along_axes_are_right_handed_screens() {
        let v = View::square([0.0, 0.0], 1.0, 4);
        let r = DVec3::new(1.0, 2.0, 3.0);
        assert!((v.clone().along(Axis::X).to_view(r) - DVec3::new(2.0, 3.0, 1.0)).length() < 1e-12);
        assert!((v.clone().along(Axis::Y).to_view(r) - DVec3::new(3.0, 1.0, 2.0)).length() < 1e-12);
        assert!((v.along(Axis::Z).to_view(r) - r).length() < 1e-12);
    }
}
