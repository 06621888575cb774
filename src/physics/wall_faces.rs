//! The walled faces of the domain box (plane walls normal to an axis), as the wall function
//! ([`super::wall_function`]) and the wall approach pressure ([`crate::boundaries::walls`])
//! see them: signed distances and outward normals.

/// A walled face of the domain box, as the wall function and the wall approach pressure see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallFace<const D: usize> {
    /// Axis normal to the face.
    pub axis: usize,
    /// +1 for a lower face (the fluid lies at larger coordinates), −1 for an upper one.
    pub inward_sign: f64,
    /// Coordinate of the wall surface along `axis` [m] (the domain face).
    pub plane_m: f64,
    /// Prescribed wall velocity [m/s].
    pub velocity_m_s: [f64; D],
}

impl<const D: usize> WallFace<D> {
    /// Signed distance of the point `x` from the wall surface, positive on the fluid side [m].
    #[inline]
    pub fn distance_m(&self, x: f64) -> f64 {
        self.inward_sign * (x - self.plane_m)
    }
}

/// The approach pressure's geometry: the walled faces (see [`crate::boundaries::walls`]).
#[derive(Clone, Debug, PartialEq)]
pub struct WallApproach<const D: usize> {
    /// Walled faces of the domain box.
    pub faces: Vec<WallFace<D>>,
}

impl<const D: usize> WallApproach<D> {
    /// Outward unit normal n_w at a wall particle at `x` (zero if it lies beyond no face).
    pub fn outward_normal(&self, x: &[f64; D]) -> [f32; D] {
        let mut n = [0.0f64; D];
        for face in &self.faces {
            if face.distance_m(x[face.axis]) < 0.0 {
                n[face.axis] -= face.inward_sign;
            }
        }
        let norm = n.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 {
            n.map(|v| (v / norm) as f32)
        } else {
            [0.0; D]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outward_normal_points_from_the_fluid_into_the_walls_beyond_which_a_particle_lies() {
        let face = |axis, upper: bool, plane_m| WallFace::<2> {
            axis,
            inward_sign: if upper { -1.0 } else { 1.0 },
            plane_m,
            velocity_m_s: [0.0; 2],
        };
        let approach = WallApproach {
            faces: vec![face(1, false, 0.0), face(1, true, 0.2), face(0, true, 1.0)],
        };
        assert_eq!(approach.outward_normal(&[0.5, 0.201]), [0.0, 1.0]);
        assert_eq!(approach.outward_normal(&[0.5, -0.001]), [0.0, -1.0]);
        let corner = approach.outward_normal(&[1.001, -0.001]);
        let half = std::f32::consts::FRAC_1_SQRT_2;
        assert!((corner[0] - half).abs() < 1e-6 && (corner[1] + half).abs() < 1e-6);
        assert_eq!(approach.outward_normal(&[0.5, 0.1]), [0.0, 0.0]);
    }
}
