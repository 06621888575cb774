//! Where the walls are: each wall is a surface with a signed distance (positive on the fluid
//! side) and an outward normal (from the fluid into the wall), so every place that asks "where
//! is the wall" takes one path: the placement of wall particles in layers beyond the surface
//! ([`crate::setup`]), the health check for a particle inside a wall ([`crate::diagnostics`]),
//! the log-law wall function (wall distance and normal, [`crate::physics::wall_function`]) and
//! the wall approach pressure ([`crate::boundaries::walls`]).
//!
//! Two surfaces exist: a face of the domain box (a plane normal to an axis) and a circular pipe
//! along x. Another shape is one more [`Surface`] variant with its distance and normal: a pipe
//! along y or z swaps the axes of [`Surface::Pipe`]; a bend is a torus, whose distance is
//! `R − |(ρ − R_b, x_axial)|` with ρ the distance from the bend's axis (docs/method.md E.1).
//! The geometry is evaluated with `glam` in `f64`, outside the SIMD pair loops.

use glam::DVec2;

/// A wall surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// A face of the domain box: the plane `x[axis] = plane_m`, the fluid on the side
    /// `inward_sign` points to (+1 for a lower face, −1 for an upper one).
    Plane {
        /// Axis normal to the face.
        axis: usize,
        /// +1 for a lower face (the fluid lies at larger coordinates), −1 for an upper one.
        inward_sign: f64,
        /// Coordinate of the wall surface along `axis` [m].
        plane_m: f64,
    },
    /// A circular pipe along x (3D only): the fluid inside `radius_m` of the axis through
    /// `(y, z) = centre_m`.
    Pipe {
        /// The axis' (y, z) [m].
        centre_m: [f64; 2],
        /// Radius of the wall surface [m].
        radius_m: f64,
    },
}

/// How far beyond a curved surface, in spacings, a particle may lie before it counts as
/// inside the wall. The lattice resolves a curved surface only to about half a spacing: the
/// fluid's outermost lattice points lie anywhere from 0 to Δx/√2 inside r = R and the wall's
/// innermost as far outside, so a particle that starts a hundredth of a spacing inside the
/// surface is beyond it after moving a hundredth of a spacing, still short of the wall
/// particles. Beyond half a spacing it is among the wall's first layer. (A face on the lattice
/// has its fluid and wall rows Δx/2 either side and no slack.)
pub const CURVED_SURFACE_SLACK_SPACINGS: f64 = 0.5;

impl Surface {
    /// The distance [m] a particle may lie beyond the surface before it is inside the wall
    /// ([`CURVED_SURFACE_SLACK_SPACINGS`] for a curved one, 0 for a plane), at spacing `dx_m`.
    pub fn crossing_slack_m(&self, dx_m: f64) -> f64 {
        match self {
            Surface::Plane { .. } => 0.0,
            Surface::Pipe { .. } => CURVED_SURFACE_SLACK_SPACINGS * dx_m,
        }
    }

    /// Signed distance of the point `x` from the surface, positive on the fluid side [m].
    #[inline]
    pub fn distance_m<const D: usize>(&self, x: &[f64; D]) -> f64 {
        match *self {
            Surface::Plane {
                axis,
                inward_sign,
                plane_m,
            } => inward_sign * (x[axis] - plane_m),
            Surface::Pipe { centre_m, radius_m } => radius_m - section_offset(x, centre_m).length(),
        }
    }

    /// Outward unit normal (from the fluid into the wall) at the point of the surface nearest
    /// `x`; on the axis of a pipe, where every direction is nearest, zero.
    #[inline]
    pub fn outward_normal<const D: usize>(&self, x: &[f64; D]) -> [f64; D] {
        let mut n = [0.0; D];
        match *self {
            Surface::Plane {
                axis, inward_sign, ..
            } => n[axis] = -inward_sign,
            Surface::Pipe { centre_m, .. } => {
                let radial = section_offset(x, centre_m).normalize_or_zero();
                (n[1], n[2]) = (radial.x, radial.y);
            }
        }
        n
    }
}

/// `(y, z) − centre` of a 3D point (a pipe exists only in 3D: the case check says so).
#[inline]
fn section_offset<const D: usize>(x: &[f64; D], centre_m: [f64; 2]) -> DVec2 {
    debug_assert!(D == 3, "a pipe wall exists only in 3D");
    DVec2::new(x[1] - centre_m[0], x[D - 1] - centre_m[1])
}

/// A wall: its surface, its prescribed velocity and its name in reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Wall<const D: usize> {
    /// Where it is.
    pub surface: Surface,
    /// Prescribed wall velocity [m/s] (tangential).
    pub velocity_m_s: [f64; D],
    /// The face (`"y-"`, ...) or `"pipe"`.
    pub name: &'static str,
    /// Particle layers beyond the surface.
    pub layers: usize,
}

impl<const D: usize> Wall<D> {
    /// Signed distance of `x` from the wall surface, positive on the fluid side [m].
    #[inline]
    pub fn distance_m(&self, x: &[f64; D]) -> f64 {
        self.surface.distance_m(x)
    }

    /// Outward unit normal at the point of the surface nearest `x`.
    #[inline]
    pub fn outward_normal(&self, x: &[f64; D]) -> [f64; D] {
        self.surface.outward_normal(x)
    }
}

/// The outward unit normal of a wall particle at `x`: the normalised sum of the outward
/// normals of the walls it lies beyond (a corner particle of two faces gets their diagonal;
/// zero if it lies beyond none).
pub fn outward_normal_beyond<const D: usize>(walls: &[Wall<D>], x: &[f64; D]) -> [f32; D] {
    let mut n = [0.0f64; D];
    for wall in walls {
        if wall.distance_m(x) < 0.0 {
            let w = wall.outward_normal(x);
            for a in 0..D {
                n[a] += w[a];
            }
        }
    }
    let norm = n.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > 0.0 {
        n.map(|v| (v / norm) as f32)
    } else {
        [0.0; D]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face<const D: usize>(axis: usize, upper: bool, plane_m: f64) -> Wall<D> {
        Wall {
            surface: Surface::Plane {
                axis,
                inward_sign: if upper { -1.0 } else { 1.0 },
                plane_m,
            },
            velocity_m_s: [0.0; D],
            name: "face",
            layers: 3,
        }
    }

    #[test]
    fn outward_normal_points_from_the_fluid_into_the_walls_beyond_which_a_particle_lies() {
        let walls = vec![face(1, false, 0.0), face(1, true, 0.2), face(0, true, 1.0)];
        assert_eq!(outward_normal_beyond(&walls, &[0.5, 0.201]), [0.0, 1.0]);
        assert_eq!(outward_normal_beyond(&walls, &[0.5, -0.001]), [0.0, -1.0]);
        let corner = outward_normal_beyond(&walls, &[1.001, -0.001]);
        let half = std::f32::consts::FRAC_1_SQRT_2;
        assert!((corner[0] - half).abs() < 1e-6 && (corner[1] + half).abs() < 1e-6);
        assert_eq!(outward_normal_beyond(&walls, &[0.5, 0.1]), [0.0, 0.0]);
    }

    #[test]
    fn a_pipe_measures_the_radial_distance_and_points_its_normal_away_from_the_axis() {
        let pipe = Surface::Pipe {
            centre_m: [1.0, 2.0],
            radius_m: 0.5,
        };
        // On the axis (any x): the whole radius; halfway out along +y: half of it.
        assert_eq!(pipe.distance_m(&[7.0, 1.0, 2.0]), 0.5);
        assert_eq!(pipe.distance_m(&[0.0, 1.25, 2.0]), 0.25);
        // Beyond the surface along the diagonal: negative, normal along the diagonal.
        let s = 0.6 / 2f64.sqrt();
        let x = [3.0, 1.0 + s, 2.0 - s];
        assert!((pipe.distance_m(&x) + 0.1).abs() < 1e-12);
        let n = pipe.outward_normal(&x);
        let h = 1.0 / 2f64.sqrt();
        assert!(n[0] == 0.0 && (n[1] - h).abs() < 1e-12 && (n[2] + h).abs() < 1e-12);
        assert_eq!(pipe.outward_normal(&[0.0, 1.0, 2.0]), [0.0; 3]);
    }

    #[test]
    fn a_plane_measures_along_its_axis_towards_the_fluid() {
        let upper = face::<3>(2, true, 1.0);
        assert_eq!(upper.distance_m(&[9.0, 9.0, 0.75]), 0.25);
        assert_eq!(upper.distance_m(&[0.0, 0.0, 1.5]), -0.5);
        assert_eq!(upper.outward_normal(&[0.0, 0.0, 0.0]), [0.0, 0.0, 1.0]);
    }
}
