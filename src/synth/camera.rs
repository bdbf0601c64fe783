//! Pinhole camera over the ground plane Z = 0 (world X east, Y north, Z up, metres).

use nalgebra::{Matrix3, Vector3};

use crate::geometry::Homography;

/// Where the camera is and where it looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Camera centre in ground coordinates, metres (z up).
    pub position: Vector3<f64>,
    /// Heading of the view direction, radians from +X towards +Y.
    pub yaw: f64,
    /// Angle between the optical axis and straight down (0 = nadir), radians.
    pub tilt: f64,
    /// Rotation about the optical axis, radians.
    pub roll: f64,
}

/// Intrinsics: focal length in pixels and principal point at the image centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length, pixels.
    pub focal: f64,
}

impl Camera {
    /// A camera with the given horizontal field of view.
    pub fn with_hfov(width: u32, height: u32, hfov_deg: f64) -> Self {
        let focal = (width as f64 / 2.0) / (hfov_deg.to_radians() / 2.0).tan();
        Self {
            width,
            height,
            focal,
        }
    }

    /// Vertical field of view, radians.
    pub fn vfov(&self) -> f64 {
        2.0 * ((self.height as f64 / 2.0) / self.focal).atan()
    }

    /// The intrinsic matrix K.
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.focal,
            0.0,
            self.width as f64 / 2.0,
            0.0,
            self.focal,
            self.height as f64 / 2.0,
            0.0,
            0.0,
            1.0,
        )
    }

    /// World-to-camera rotation (rows: camera x right, y down, z forward, in world axes).
    pub fn rotation(pose: &Pose) -> Matrix3<f64> {
        let heading = Vector3::new(pose.yaw.cos(), pose.yaw.sin(), 0.0);
        let right = Vector3::new(pose.yaw.sin(), -pose.yaw.cos(), 0.0);
        let down = Vector3::new(0.0, 0.0, -1.0);
        let z = (down * pose.tilt.cos() + heading * pose.tilt.sin()).normalize();
        let x0 = right;
        let y0 = z.cross(&x0);
        let (s, c) = pose.roll.sin_cos();
        let x = x0 * c + y0 * s;
        let y = -x0 * s + y0 * c;
        Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()])
    }

    /// Camera coordinates of a world point.
    pub fn to_camera(pose: &Pose, p: &Vector3<f64>) -> Vector3<f64> {
        Self::rotation(pose) * (p - pose.position)
    }

    /// Pixel of a world point, `None` when it is behind (or too close to) the camera.
    pub fn project(&self, pose: &Pose, p: &Vector3<f64>) -> Option<(f64, f64)> {
        let c = Self::to_camera(pose, p);
        if c.z < 0.5 {
            return None;
        }
        Some((
            self.focal * c.x / c.z + self.width as f64 / 2.0,
            self.focal * c.y / c.z + self.height as f64 / 2.0,
        ))
    }

    /// Homography from ground coordinates (X, Y) to pixels: `K [r1 r2 -R C]`.
    pub fn ground_to_image(&self, pose: &Pose) -> Homography {
        let r = Self::rotation(pose);
        let t = -(r * pose.position);
        let m = Matrix3::from_columns(&[r.column(0).into_owned(), r.column(1).into_owned(), t]);
        Homography(self.k() * m).normalized()
    }
}
