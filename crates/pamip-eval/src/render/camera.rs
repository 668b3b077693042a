//! A perspective pinhole camera.
//!
//! Camera space: `x` right, `y` up, the camera looks along `-z` (OpenGL's convention). Pixel
//! coordinates: `x` to the right, `y` down, pixel `(i, j)` is the square `[i, i+1] x [j, j+1]`
//! with its centre at `(i + 1/2, j + 1/2)`. The vertical field of view spans the image height;
//! pixels are square.

use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: DVec3,
    pub target: DVec3,
    /// Approximate up direction (made orthogonal to the view direction).
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f64,
    pub width: usize,
    pub height: usize,
}

impl Camera {
    /// A camera at `eye` looking at `target`. If `up` is (nearly) parallel to the view direction
    /// another axis is used.
    pub fn look_at(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        fov_y_deg: f64,
        width: usize,
        height: usize,
    ) -> Camera {
        Camera {
            eye,
            target,
            up,
            fov_y_deg,
            width,
            height,
        }
    }

    /// The camera's orthonormal axes in world space: right, up, back (`eye - target`).
    pub fn axes(&self) -> (DVec3, DVec3, DVec3) {
        let back = (self.eye - self.target).normalize();
        let mut up = self.up.normalize_or_zero();
        if up.cross(back).length() < 1e-6 {
            up = if back.y.abs() < 0.9 {
                DVec3::Y
            } else {
                DVec3::Z
            };
        }
        let right = up.cross(back).normalize();
        let up = back.cross(right);
        (right, up, back)
    }

    /// Focal length in pixels: `(height / 2) / tan(fov / 2)`.
    pub fn focal(&self) -> f64 {
        0.5 * self.height as f64 / (0.5 * self.fov_y_deg.to_radians()).tan()
    }

    /// The image centre in pixel coordinates.
    pub fn centre(&self) -> (f64, f64) {
        (0.5 * self.width as f64, 0.5 * self.height as f64)
    }

    /// World -> camera space.
    pub fn to_camera(&self, p: DVec3) -> DVec3 {
        let (r, u, b) = self.axes();
        let d = p - self.eye;
        DVec3::new(d.dot(r), d.dot(u), d.dot(b))
    }

    /// A world -> camera transform with the axes computed once.
    pub fn transform(&self) -> impl Fn(DVec3) -> DVec3 {
        let (r, u, b) = self.axes();
        let eye = self.eye;
        move |p| {
            let d = p - eye;
            DVec3::new(d.dot(r), d.dot(u), d.dot(b))
        }
    }

    /// Camera-space point (with `z < 0`) -> pixel coordinates.
    pub fn project(&self, c: DVec3) -> (f64, f64) {
        let f = self.focal();
        let (cx, cy) = self.centre();
        (cx + f * c.x / -c.z, cy - f * c.y / -c.z)
    }

    /// Distance from the eye to the target.
    pub fn distance(&self) -> f64 {
        (self.eye - self.target).length()
    }

    /// For the tests: a camera on the z axis at `z` looking at the origin, y up.
    #[cfg(test)]
    pub(crate) fn on_z_axis(z: f64, fov_y_deg: f64, width: usize, height: usize) -> Camera {
        Camera::look_at(
            DVec3::new(0.0, 0.0, z),
            DVec3::ZERO,
            DVec3::Y,
            fov_y_deg,
            width,
            height,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_the_centre_and_axes_are_right_handed() {
        let c = Camera::on_z_axis(5.0, 60.0, 200, 100);
        let p = c.to_camera(DVec3::ZERO);
        assert!((p - DVec3::new(0.0, 0.0, -5.0)).length() < 1e-12);
        assert_eq!(c.project(p), (100.0, 50.0));
        // +x world is to the right, +y world is up (smaller pixel y).
        let (x, y) = c.project(c.to_camera(DVec3::new(1.0, 1.0, 0.0)));
        assert!(x > 100.0 && y < 50.0);
        // The top edge of the field of view maps to pixel row 0.
        let t = (30f64).to_radians().tan() * 5.0;
        let (_, y) = c.project(c.to_camera(DVec3::new(0.0, t, 0.0)));
        assert!(y.abs() < 1e-9);
        // Looking straight down still works.
        let d = Camera::look_at(DVec3::Y * 3.0, DVec3::ZERO, DVec3::Y, 45.0, 8, 8);
        let (r, u, b) = d.axes();
        assert!((r.cross(u) - b).length() < 1e-12);
    }
}
