//! Linear interpolation between scattered points across a section: a coupled partner's
//! profile over (y, z) (method.md F.8). The points' Delaunay triangulation (`spade`) gives
//! each section point the barycentric weights of the triangle holding it, so a field linear
//! over the section is reproduced exactly; outside the points' convex hull (between the
//! outermost points and the wall) the nearest point's value is held, as a profile table holds
//! its end values beyond its ends.

use spade::{DelaunayTriangulation, FloatTriangulation, Point2, Triangulation};
use std::sync::Arc;

/// Scattered points across a section and their triangulation (shared between clones: a
/// coupled inflow holds each frame twice).
#[derive(Clone)]
pub struct ScatteredSection {
    points_m: Vec<[f64; 2]>,
    mesh: Arc<DelaunayTriangulation<Point2<f64>>>,
}

/// Why points cannot be triangulated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScatteredError {
    /// No points.
    #[error("no points")]
    Empty,
    /// A coordinate is not finite or too large for the triangulation's exact predicates.
    #[error("point {index} ({y_m}, {z_m}) cannot be triangulated")]
    Invalid {
        /// Its index.
        index: usize,
        /// y [m].
        y_m: f64,
        /// z [m].
        z_m: f64,
    },
    /// Two points coincide.
    #[error("two points coincide")]
    Duplicate,
}

impl ScatteredSection {
    /// Triangulates `points_m` (y, z) [m], keeping their order as indices.
    pub fn new(points_m: Vec<[f64; 2]>) -> Result<Self, ScatteredError> {
        if points_m.is_empty() {
            return Err(ScatteredError::Empty);
        }
        for (index, p) in points_m.iter().enumerate() {
            if spade::validate_coordinate(p[0]).is_err()
                || spade::validate_coordinate(p[1]).is_err()
            {
                return Err(ScatteredError::Invalid {
                    index,
                    y_m: p[0],
                    z_m: p[1],
                });
            }
        }
        let vertices = points_m.iter().map(|p| Point2::new(p[0], p[1])).collect();
        // Stable: vertex k is point k.
        let mesh = DelaunayTriangulation::bulk_load_stable(vertices)
            .map_err(|_| ScatteredError::Duplicate)?;
        if mesh.num_vertices() != points_m.len() {
            return Err(ScatteredError::Duplicate);
        }
        Ok(Self {
            points_m,
            mesh: Arc::new(mesh),
        })
    }

    /// The points (y, z) [m].
    pub fn points_m(&self) -> &[[f64; 2]] {
        &self.points_m
    }

    /// The interpolation weights at the section point `point` (y, z) [m]: (point index,
    /// weight) pairs summing to 1, at most three.
    pub fn weights(&self, point: [f64; 2]) -> Weights {
        let mut w = Weights::default();
        let p = Point2::new(point[0], point[1]);
        let mut found = Vec::with_capacity(3);
        self.mesh.barycentric().get_weights(p, &mut found);
        if found.is_empty() {
            let nearest = self.mesh.nearest_neighbor(p).map_or(0, |v| v.fix().index());
            w.push(nearest, 1.0);
        } else {
            for (v, weight) in found {
                w.push(v.index(), weight);
            }
        }
        w
    }

    /// `values(k)` of point k interpolated at the section point `point` (y, z) [m].
    pub fn at(&self, values: impl Fn(usize) -> f64, point: [f64; 2]) -> f64 {
        self.weights(point)
            .iter()
            .map(|&(k, w)| w * values(k))
            .sum()
    }
}

impl std::fmt::Debug for ScatteredSection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScatteredSection")
            .field("points_m", &self.points_m)
            .finish_non_exhaustive()
    }
}

/// The triangulation follows from the points.
impl PartialEq for ScatteredSection {
    fn eq(&self, other: &Self) -> bool {
        self.points_m == other.points_m
    }
}

/// Up to three (point index, weight) pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Weights {
    pairs: [(usize, f64); 3],
    len: usize,
}

impl Weights {
    fn push(&mut self, index: usize, weight: f64) {
        self.pairs[self.len] = (index, weight);
        self.len += 1;
    }

    /// The pairs.
    pub fn iter(&self) -> impl Iterator<Item = &(usize, f64)> {
        self.pairs[..self.len].iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of spacing 0.1 clipped to the unit disc, as a partner would send it.
    fn disc_grid() -> Vec<[f64; 2]> {
        let mut points = Vec::new();
        for i in -10..=10 {
            for k in -10..=10 {
                let p = [0.1 * i as f64, 0.1 * k as f64];
                if p[0].hypot(p[1]) <= 1.0 {
                    points.push(p);
                }
            }
        }
        points
    }

    #[test]
    fn a_linear_field_is_reproduced_inside_the_points_and_held_beyond_them() {
        let points = disc_grid();
        let field = |p: [f64; 2]| 2.0 + 0.5 * p[0] - 1.5 * p[1];
        let values: Vec<f64> = points.iter().map(|&p| field(p)).collect();
        let s = ScatteredSection::new(points.clone()).unwrap();
        for q in [[0.0, 0.0], [0.33, -0.21], [-0.71, 0.55], [0.05, 0.95]] {
            let u = s.at(|k| values[k], q);
            assert!(
                (u - field(q)).abs() < 1e-12,
                "{q:?}: {u} against {}",
                field(q)
            );
            let total: f64 = s.weights(q).iter().map(|p| p.1).sum();
            assert!((total - 1.0).abs() < 1e-12);
        }
        // At a point: its own value. Beyond the hull (near the wall): the nearest point's.
        assert_eq!(s.at(|k| values[k], points[7]), values[7]);
        let wall = [0.0, 0.999];
        let nearest = points
            .iter()
            .position(|&p| p == [0.0, 1.0])
            .expect("the grid reaches the circle on the axes");
        let held = s.at(|k| values[k], [0.0, 1.2]);
        assert_eq!(held, values[nearest]);
        assert!((s.at(|k| values[k], wall) - field(wall)).abs() < 1e-12);
    }

    #[test]
    fn points_on_a_line_hold_the_nearest_value() {
        let s = ScatteredSection::new(vec![[0.0, 0.0], [0.0, 1.0], [0.0, 2.0]]).unwrap();
        assert_eq!(s.at(|k| k as f64, [0.4, 1.9]), 2.0);
        assert_eq!(s.at(|k| k as f64, [-3.0, 0.4]), 0.0);
    }

    #[test]
    fn no_points_coinciding_points_and_non_finite_ones_are_refused() {
        assert_eq!(
            ScatteredSection::new(Vec::new()).unwrap_err(),
            ScatteredError::Empty
        );
        assert_eq!(
            ScatteredSection::new(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]).unwrap_err(),
            ScatteredError::Duplicate
        );
        assert!(matches!(
            ScatteredSection::new(vec![[0.0, 0.0], [f64::NAN, 0.0]]).unwrap_err(),
            ScatteredError::Invalid { index: 1, .. }
        ));
    }
}
