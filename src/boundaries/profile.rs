//! Prescribed inflow profiles u(y, z) over the open boundary's cross-section and their time
//! factors f(t) (method.md F.2, J.3).
//!
//! The section is a plane channel (walls at `y0` and `y0 + H`, η = (y − y0)/H; in 3D the
//! plates' z is periodic and the profile does not depend on it) or a circle of radius R
//! (ρ = r/R, r the distance from the pipe's axis in the y–z plane). Every analytic profile is
//! a function of the section position and a bulk velocity U (the mean over the section):
//!
//! ```text
//!             channel                                    circle
//! uniform     u = U                                      u = U
//! parabolic   u = 6 U η (1 − η)  (plane Poiseuille)      u = 2 U (1 − ρ²)  (Hagen–Poiseuille)
//! power law   u = U (n + 1)/n · (1 − |2η − 1|)^(1/n)     u = U (n + 1)(2n + 1)/(2n²) · (1 − ρ)^(1/n)
//! log law     u⁺ = y⁺ (y⁺ < 11.06), (1/κ) ln y⁺ + B (κ = 0.41, B = 5.2), y⁺ = y_w u_τ/ν,
//!             y_w the distance to the nearest wall, u_τ by bisection so that the bulk is U
//! layers      u = U_k in the k-th band lower_k ≤ y < upper_k (a stratified inflow)
//! table       piecewise linear through (y, u) points, held constant beyond the ends
//! grid        bilinear over a (y, z) grid, held constant beyond its edges
//! ```
//!
//! The time factor multiplies the whole profile: constant, a smooth ramp ½(1 − cos πt/T) to 1,
//! a sinusoid 1 + a sin(2πt/T), or a piecewise-linear table.

use super::scattered::ScatteredSection;
use crate::geometry::Surface;

/// von Kármán constant κ of the log law.
pub const KARMAN: f64 = 0.41;
/// Additive constant B of the log law (smooth wall).
pub const LOG_LAW_B: f64 = 5.2;
/// y⁺ where the viscous sublayer u⁺ = y⁺ meets the log law (continuous there).
pub const SUBLAYER_Y_PLUS: f64 = 11.06;

/// The cross-section an open boundary spans, normal to its x axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CrossSection {
    /// Between plane walls at y0 and y0 + H (in 3D the plates' z is periodic).
    Channel {
        /// Lower wall y [m].
        y0_m: f64,
        /// Height H [m].
        height_m: f64,
    },
    /// A circle of radius R about the pipe's axis.
    Circle {
        /// The axis' (y, z) [m].
        centre_m: [f64; 2],
        /// R [m].
        radius_m: f64,
    },
}

impl CrossSection {
    /// The section's lowest y and its extent along y [m] (H, or the diameter 2R).
    pub fn y_extent_m(&self) -> (f64, f64) {
        match *self {
            CrossSection::Channel { y0_m, height_m } => (y0_m, height_m),
            CrossSection::Circle { centre_m, radius_m } => (centre_m[0] - radius_m, 2.0 * radius_m),
        }
    }

    /// The wall surface that bounds the section (a channel's lower plate: both plates are
    /// lattice faces alike).
    pub fn wall_surface(&self) -> Surface {
        match *self {
            CrossSection::Channel { y0_m, .. } => Surface::Plane {
                axis: 1,
                inward_sign: 1.0,
                plane_m: y0_m,
            },
            CrossSection::Circle { centre_m, radius_m } => Surface::Pipe { centre_m, radius_m },
        }
    }

    /// Distance from the point (y, z) [m] to the nearest wall, negative beyond one [m].
    pub fn wall_distance_m(&self, [y, z]: [f64; 2]) -> f64 {
        match *self {
            CrossSection::Channel { y0_m, height_m } => (y - y0_m).min(y0_m + height_m - y),
            CrossSection::Circle { centre_m, radius_m } => {
                radius_m - (y - centre_m[0]).hypot(z - centre_m[1])
            }
        }
    }

    /// r/R of the point (y, z) (circle), or |2η − 1| (channel): 0 on the axis, 1 at a wall.
    fn wall_coordinate(&self, [y, z]: [f64; 2]) -> f64 {
        match *self {
            CrossSection::Channel { y0_m, height_m } => {
                (2.0 * ((y - y0_m) / height_m).clamp(0.0, 1.0) - 1.0).abs()
            }
            CrossSection::Circle { centre_m, radius_m } => {
                ((y - centre_m[0]).hypot(z - centre_m[1]) / radius_m).min(1.0)
            }
        }
    }

    /// Points and area weights (relative) of a midpoint quadrature over the section: `n` rows
    /// across a channel (its z is periodic; weight 1), `n` × `n` polar cells of equal Δr and
    /// Δθ over a circle (weight r/R, the cell's area relative to Δr R Δθ).
    pub fn quadrature(&self, n: usize) -> Vec<([f64; 2], f64)> {
        match *self {
            CrossSection::Channel { y0_m, height_m } => (0..n)
                .map(|k| {
                    let y = y0_m + (k as f64 + 0.5) * height_m / n as f64;
                    ([y, 0.0], 1.0)
                })
                .collect(),
            CrossSection::Circle { centre_m, radius_m } => {
                let m = n.max(1);
                let mut points = Vec::with_capacity(m * m);
                for i in 0..m {
                    let rho = (i as f64 + 0.5) / m as f64;
                    for j in 0..m {
                        let theta = std::f64::consts::TAU * (j as f64 + 0.5) / m as f64;
                        let r = rho * radius_m;
                        points.push((
                            [centre_m[0] + r * theta.sin(), centre_m[1] + r * theta.cos()],
                            rho,
                        ));
                    }
                }
                points
            }
        }
    }

    /// Mean of `f` over the section by [`Self::quadrature`].
    pub fn mean(&self, n: usize, f: impl Fn([f64; 2]) -> f64) -> f64 {
        let (sum, weight) = self
            .quadrature(n)
            .into_iter()
            .fold((0.0, 0.0), |(s, w), (p, wp)| (s + wp * f(p), w + wp));
        sum / weight
    }
}

/// An axial velocity profile over the section.
#[derive(Clone, Debug, PartialEq)]
pub enum VelocityProfile {
    /// u = U.
    Uniform {
        /// U [m/s].
        velocity_m_s: f64,
    },
    /// Plane Poiseuille with bulk velocity U.
    Parabolic {
        /// U [m/s].
        mean_velocity_m_s: f64,
    },
    /// Power law with exponent n and bulk velocity U.
    PowerLaw {
        /// U [m/s].
        mean_velocity_m_s: f64,
        /// n.
        exponent: f64,
    },
    /// Law of the wall from both walls.
    LogLaw {
        /// Friction velocity u_τ [m/s] (solved for the bulk velocity).
        friction_velocity_m_s: f64,
        /// Kinematic viscosity ν [m²/s].
        kinematic_viscosity_m2_s: f64,
    },
    /// A uniform velocity per band of y (a stratified inflow).
    Layers {
        /// (lower y [m], upper y [m], u [m/s]); the first band holding y wins, the last one
        /// extends above and the first below.
        layers: Vec<[f64; 3]>,
    },
    /// Piecewise linear through (y [m], u [m/s]).
    Table {
        /// Points with increasing y.
        points: Vec<[f64; 2]>,
    },
    /// Bilinear over a grid of (y, z) nodes.
    Grid(GridTable),
}

/// u [m/s] on the nodes of a (y, z) grid, interpolated bilinearly and held constant beyond
/// its edges.
#[derive(Clone, Debug, PartialEq)]
pub struct GridTable {
    /// Node heights, strictly increasing [m].
    pub y_m: Vec<f64>,
    /// Node z, strictly increasing [m].
    pub z_m: Vec<f64>,
    /// u at node (y_m[i], z_m[j]) in row i, column j [m/s].
    pub u_m_s: Vec<Vec<f64>>,
}

impl GridTable {
    /// Bilinear interpolation at (y, z), held at the edges.
    pub fn at(&self, [y, z]: [f64; 2]) -> f64 {
        let (i, sy) = bracket(&self.y_m, y);
        let (j, sz) = bracket(&self.z_m, z);
        let u = |a: usize, b: usize| self.u_m_s[a][b];
        let (i1, j1) = (
            (i + 1).min(self.y_m.len() - 1),
            (j + 1).min(self.z_m.len() - 1),
        );
        (1.0 - sy) * ((1.0 - sz) * u(i, j) + sz * u(i, j1))
            + sy * ((1.0 - sz) * u(i1, j) + sz * u(i1, j1))
    }
}

/// The node below `x` in increasing `nodes` and the weight of the one above, held at the ends.
fn bracket(nodes: &[f64], x: f64) -> (usize, f64) {
    let n = nodes.len();
    if n < 2 || x <= nodes[0] {
        return (0, 0.0);
    }
    if x >= nodes[n - 1] {
        return (n - 1, 0.0);
    }
    let k = nodes.partition_point(|&v| v <= x).clamp(1, n - 1);
    (k - 1, (x - nodes[k - 1]) / (nodes[k] - nodes[k - 1]))
}

/// A time factor f(t).
#[derive(Clone, Debug, PartialEq)]
pub enum TimeFunction {
    /// f = 1.
    Constant,
    /// ½(1 − cos πt/T) until T, then 1.
    Ramp {
        /// T [s].
        duration_s: f64,
    },
    /// 1 + a sin(2πt/T).
    Sinusoid {
        /// a.
        amplitude_ratio: f64,
        /// T [s].
        period_s: f64,
    },
    /// Piecewise linear through (t [s], f).
    Table {
        /// Points with increasing t.
        points: Vec<[f64; 2]>,
    },
}

/// Linear interpolation through `points` (increasing first coordinate), held at the ends.
pub fn interpolate(points: &[[f64; 2]], x: f64) -> f64 {
    match points {
        [] => 0.0,
        [only] => only[1],
        _ => {
            let k = points.partition_point(|p| p[0] <= x);
            if k == 0 {
                return points[0][1];
            }
            if k == points.len() {
                return points[k - 1][1];
            }
            let [x0, y0] = points[k - 1];
            let [x1, y1] = points[k];
            y0 + (y1 - y0) * (x - x0) / (x1 - x0)
        }
    }
}

/// Log-law u(y_w) [m/s] for friction velocity `u_tau` and viscosity `nu`.
fn log_law(y_wall_m: f64, u_tau: f64, nu: f64) -> f64 {
    let y_plus = y_wall_m.max(0.0) * u_tau / nu;
    let u_plus = if y_plus < SUBLAYER_Y_PLUS {
        y_plus
    } else {
        y_plus.ln() / KARMAN + LOG_LAW_B
    };
    u_plus * u_tau
}

/// Points of the midpoint rule used for the log law's bulk velocity.
const BULK_SAMPLES: usize = 4000;

/// Bulk velocity of the log law over `section` [m/s]: the midpoint rule over the wall
/// distance (across a channel, or along the radius of a circle weighted by 2r/R²).
fn log_law_bulk(section: &CrossSection, u_tau: f64, nu: f64) -> f64 {
    match *section {
        CrossSection::Channel { height_m, .. } => {
            let dy = height_m / BULK_SAMPLES as f64;
            (0..BULK_SAMPLES)
                .map(|k| {
                    let y = (k as f64 + 0.5) * dy;
                    log_law(y.min(height_m - y), u_tau, nu)
                })
                .sum::<f64>()
                / BULK_SAMPLES as f64
        }
        CrossSection::Circle { radius_m, .. } => {
            (0..BULK_SAMPLES)
                .map(|k| {
                    let rho = (k as f64 + 0.5) / BULK_SAMPLES as f64;
                    2.0 * rho * log_law((1.0 - rho) * radius_m, u_tau, nu)
                })
                .sum::<f64>()
                / BULK_SAMPLES as f64
        }
    }
}

/// u_τ [m/s] whose log law has bulk velocity `mean_m_s` over `section` (bisection; the bulk
/// is monotone in u_τ).
pub fn log_law_friction_velocity(mean_m_s: f64, section: &CrossSection, nu: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, mean_m_s.max(f64::MIN_POSITIVE));
    while log_law_bulk(section, hi, nu) < mean_m_s {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if log_law_bulk(section, mid, nu) < mean_m_s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

impl VelocityProfile {
    /// u [m/s] at the section point (y, z) [m].
    pub fn at(&self, point: [f64; 2], section: &CrossSection) -> f64 {
        let circle = matches!(section, CrossSection::Circle { .. });
        // 0 on the axis (the channel's mid-plane), 1 at the wall.
        let s = section.wall_coordinate(point);
        match self {
            VelocityProfile::Uniform { velocity_m_s } => *velocity_m_s,
            VelocityProfile::Parabolic { mean_velocity_m_s } => {
                if circle {
                    2.0 * mean_velocity_m_s * (1.0 - s * s)
                } else {
                    // 6 η (1 − η) = 1.5 (1 − (2η − 1)²).
                    let (y0, h) = section.y_extent_m();
                    let eta = ((point[0] - y0) / h).clamp(0.0, 1.0);
                    6.0 * mean_velocity_m_s * eta * (1.0 - eta)
                }
            }
            VelocityProfile::PowerLaw {
                mean_velocity_m_s,
                exponent: n,
            } => {
                let shape = (1.0 - s).powf(1.0 / n);
                if circle {
                    mean_velocity_m_s * (n + 1.0) * (2.0 * n + 1.0) / (2.0 * n * n) * shape
                } else {
                    mean_velocity_m_s * (n + 1.0) / n * shape
                }
            }
            VelocityProfile::LogLaw {
                friction_velocity_m_s,
                kinematic_viscosity_m2_s,
            } => {
                let y_wall = match *section {
                    CrossSection::Channel { y0_m, height_m } => {
                        let eta = ((point[0] - y0_m) / height_m).clamp(0.0, 1.0);
                        eta.min(1.0 - eta) * height_m
                    }
                    CrossSection::Circle { .. } => section.wall_distance_m(point).max(0.0),
                };
                log_law(y_wall, *friction_velocity_m_s, *kinematic_viscosity_m2_s)
            }
            VelocityProfile::Layers { layers } => layers
                .iter()
                .find(|l| point[0] >= l[0] && point[0] < l[1])
                .or(layers.last().filter(|l| point[0] >= l[1]))
                .or(layers.first())
                .map_or(0.0, |l| l[2]),
            VelocityProfile::Table { points } => interpolate(points, point[0]),
            VelocityProfile::Grid(grid) => grid.at(point),
        }
    }

    /// Smallest and largest u over the section [m/s]: sampled on 1000 rows of a channel or
    /// a 200 × 200 polar grid of a circle, and on the table's points inside the section.
    pub fn range(&self, section: &CrossSection) -> (f64, f64) {
        let mut points: Vec<[f64; 2]> = match *section {
            CrossSection::Channel { y0_m, height_m } => (0..=1000)
                .map(|k| [y0_m + height_m * k as f64 / 1000.0, 0.0])
                .collect(),
            CrossSection::Circle { .. } => section
                .quadrature(200)
                .into_iter()
                .map(|(p, _)| p)
                .collect(),
        };
        let (y0, h) = section.y_extent_m();
        match self {
            VelocityProfile::Table { points: table } => {
                points.extend(table.iter().map(|p| [p[0], 0.0]));
            }
            VelocityProfile::Layers { layers } => {
                points.extend(layers.iter().flat_map(|l| [[l[0], 0.0], [l[1], 0.0]]));
            }
            VelocityProfile::Grid(g) => {
                for &y in &g.y_m {
                    for &z in &g.z_m {
                        points.push([y, z]);
                    }
                }
            }
            _ => {}
        }
        points
            .iter()
            .filter(|p| match section {
                CrossSection::Channel { .. } => p[0] >= y0 && p[0] <= y0 + h,
                CrossSection::Circle { .. } => section.wall_distance_m(**p) >= 0.0,
            })
            .map(|&p| self.at(p, section))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), u| {
                (lo.min(u), hi.max(u))
            })
    }
}

impl TimeFunction {
    /// f(t).
    pub fn at(&self, t_s: f64) -> f64 {
        match self {
            TimeFunction::Constant => 1.0,
            TimeFunction::Ramp { duration_s } => {
                if t_s >= *duration_s {
                    1.0
                } else {
                    0.5 * (1.0 - (std::f64::consts::PI * t_s.max(0.0) / duration_s).cos())
                }
            }
            TimeFunction::Sinusoid {
                amplitude_ratio,
                period_s,
            } => 1.0 + amplitude_ratio * (std::f64::consts::TAU * t_s / period_s).sin(),
            TimeFunction::Table { points } => interpolate(points, t_s),
        }
    }

    /// Smallest and largest factor over all times.
    pub fn range(&self) -> (f64, f64) {
        match self {
            TimeFunction::Constant => (1.0, 1.0),
            TimeFunction::Ramp { .. } => (0.0, 1.0),
            TimeFunction::Sinusoid {
                amplitude_ratio, ..
            } => (1.0 - amplitude_ratio.abs(), 1.0 + amplitude_ratio.abs()),
            TimeFunction::Table { points } => points
                .iter()
                .map(|p| p[1])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), f| {
                    (lo.min(f), hi.max(f))
                }),
        }
    }
}

/// What the coordinate of a coupled inflow frame measures across the section.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameAxis {
    /// The height y [m] (from the domain's lower corner): across a channel, or over a pipe's
    /// section constant along z (a stratified profile).
    Height,
    /// The distance from a pipe's axis at `centre_m` (y, z) [m]: an axisymmetric profile.
    Radius {
        /// The axis (y, z) [m].
        centre_m: [f64; 2],
    },
    /// Scattered points (y, z) [m] across a pipe's section, in the frame's point order
    /// (`coord_m` holds their y): a profile over the whole section.
    Section(ScatteredSection),
}

/// One inflow frame from a coupled partner, valid at `t_s`: points across the section with
/// increasing coordinate ([`FrameAxis`]: the height, or the distance from a pipe's axis) [m],
/// axial velocity [m/s], gauge pressure [Pa] and the volume fraction of each phase.
#[derive(Clone, Debug, PartialEq)]
pub struct InflowFrame {
    /// Time the frame is valid at [s].
    pub t_s: f64,
    /// What `coord_m` measures.
    pub axis: FrameAxis,
    /// Point coordinates [m], non-decreasing (a step between layers repeats one).
    pub coord_m: Vec<f64>,
    /// Axial velocity [m/s].
    pub u_m_s: Vec<f64>,
    /// Gauge pressure [Pa] (recorded, not imposed).
    pub p_gauge_pa: Vec<f64>,
    /// Volume fraction of each phase.
    pub alpha: Vec<[f64; crate::physics::MAX_PHASES]>,
}

impl InflowFrame {
    /// Piecewise-linear interpolation of `values` at the section point `point`, held
    /// constant beyond the ends (over scattered points: linear over their triangulation, the
    /// nearest point's value beyond it).
    fn at(&self, values: impl Fn(usize) -> f64, point: [f64; 2]) -> f64 {
        let s = match &self.axis {
            FrameAxis::Height => point[0],
            FrameAxis::Radius { centre_m } => {
                (point[0] - centre_m[0]).hypot(point[1] - centre_m[1])
            }
            FrameAxis::Section(points) => return points.at(values, point),
        };
        let c = &self.coord_m;
        match c.len() {
            0 => 0.0,
            1 => values(0),
            n => {
                if s <= c[0] {
                    return values(0);
                }
                if s >= c[n - 1] {
                    return values(n - 1);
                }
                let j = c.partition_point(|&v| v <= s).clamp(1, n - 1);
                let w = (s - c[j - 1]) / (c[j] - c[j - 1]);
                values(j - 1) * (1.0 - w) + values(j) * w
            }
        }
    }

    /// Axial velocity at the section point `point` (y, z) [m/s].
    pub fn velocity(&self, point: [f64; 2]) -> f64 {
        self.at(|k| self.u_m_s[k], point)
    }

    /// Volume fraction of `phase` at the section point `point` (y, z).
    pub fn fraction(&self, phase: usize, point: [f64; 2]) -> f64 {
        self.at(|k| self.alpha[k][phase], point)
    }
}

/// The inflow a coupled partner prescribes over one window: linear in time from the frame
/// valid at the window's start to the one valid at its end, or one frame held.
#[derive(Clone, Debug, PartialEq)]
pub struct CoupledInflow {
    /// Frame at (or before) the window start.
    pub before: InflowFrame,
    /// Frame at the window end (equal to `before` when held).
    pub after: InflowFrame,
}

impl CoupledInflow {
    /// Linear in time between two frames.
    pub fn linear(before: InflowFrame, after: InflowFrame) -> Self {
        Self { before, after }
    }

    /// One frame, constant in time.
    pub fn held(frame: InflowFrame) -> Self {
        Self {
            before: frame.clone(),
            after: frame,
        }
    }

    /// Weight of the later frame at `t_s`, in [0, 1].
    fn weight(&self, t_s: f64) -> f64 {
        let (t0, t1) = (self.before.t_s, self.after.t_s);
        if t1 > t0 {
            ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Axial velocity at the section point `point` (y, z) and time `t_s` [m/s].
    pub fn velocity(&self, point: [f64; 2], t_s: f64) -> f64 {
        let w = self.weight(t_s);
        (1.0 - w) * self.before.velocity(point) + w * self.after.velocity(point)
    }

    /// The phase with the largest volume fraction at the section point `point` and time
    /// `t_s`, among the first `phases`.
    pub fn phase(&self, point: [f64; 2], t_s: f64, phases: usize) -> u8 {
        let w = self.weight(t_s);
        (0..phases.min(crate::physics::MAX_PHASES))
            .map(|k| {
                let a =
                    (1.0 - w) * self.before.fraction(k, point) + w * self.after.fraction(k, point);
                (k, a)
            })
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
            .map_or(0, |(k, _)| k as u8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(height: f64) -> CrossSection {
        CrossSection::Channel {
            y0_m: 0.0,
            height_m: height,
        }
    }

    fn circle(radius: f64) -> CrossSection {
        CrossSection::Circle {
            centre_m: [0.3, -0.2],
            radius_m: radius,
        }
    }

    fn bulk(profile: &VelocityProfile, section: &CrossSection) -> f64 {
        section.mean(2000, |p| profile.at(p, section))
    }

    #[test]
    fn every_analytic_profile_has_its_bulk_velocity_over_both_sections() {
        let h = 0.2;
        for section in [channel(h), circle(0.5 * h)] {
            let u_tau = log_law_friction_velocity(2.0, &section, 1e-6);
            for p in [
                VelocityProfile::Uniform { velocity_m_s: 2.0 },
                VelocityProfile::Parabolic {
                    mean_velocity_m_s: 2.0,
                },
                VelocityProfile::PowerLaw {
                    mean_velocity_m_s: 2.0,
                    exponent: 7.0,
                },
                VelocityProfile::LogLaw {
                    friction_velocity_m_s: u_tau,
                    kinematic_viscosity_m2_s: 1e-6,
                },
            ] {
                let b = bulk(&p, &section);
                assert!((b - 2.0).abs() < 2e-3, "{section:?} {p:?}: bulk {b}");
            }
            // Re = 4e5 on the height or diameter: u_τ/U about 0.04 (Dean's c_f ≈ 0.0033,
            // Blasius' 0.0032 in a pipe).
            assert!((0.03..0.05).contains(&(u_tau / 2.0)), "u_tau {u_tau}");
        }
    }

    #[test]
    fn the_circle_has_its_distance_and_its_developed_profile() {
        let s = circle(0.1);
        assert!((s.wall_distance_m([0.3, -0.2]) - 0.1).abs() < 1e-15);
        assert!((s.wall_distance_m([0.3 + 0.06, -0.2 + 0.08])).abs() < 1e-15);
        assert!(s.wall_distance_m([0.3, -0.31]) < 0.0);
        assert_eq!(s.y_extent_m(), (0.3 - 0.1, 0.2));
        let hp = VelocityProfile::Parabolic {
            mean_velocity_m_s: 1.5,
        };
        // 2U on the axis, 2U (1 − ρ²) at ρ = 0.6 in any direction, 0 at the wall.
        assert!((hp.at([0.3, -0.2], &s) - 3.0).abs() < 1e-12);
        assert!((hp.at([0.3 - 0.036, -0.2 - 0.048], &s) - 3.0 * 0.64).abs() < 1e-12);
        assert!(hp.at([0.3, -0.1], &s).abs() < 1e-12);
        assert_eq!(hp.range(&s).1, 3.0 * (1.0 - (0.5f64 / 200.0).powi(2)));
    }

    #[test]
    fn layers_and_grids_give_the_section_their_values() {
        let s = circle(1.0);
        let layers = VelocityProfile::Layers {
            layers: vec![[-0.7, 0.0, 2.0], [0.0, 1.3, 0.5]],
        };
        assert_eq!(layers.at([-0.5, 0.0], &s), 2.0);
        assert_eq!(layers.at([0.5, 0.0], &s), 0.5);
        // Below the first band, the first; above the last, the last.
        assert_eq!(layers.at([-0.9, 0.0], &s), 2.0);
        assert_eq!(layers.at([1.29, 0.0], &s), 0.5);
        let grid = VelocityProfile::Grid(GridTable {
            y_m: vec![0.0, 1.0],
            z_m: vec![0.0, 2.0],
            u_m_s: vec![vec![1.0, 3.0], vec![2.0, 4.0]],
        });
        // Bilinear: u = 1 + y + z; held beyond the edges.
        assert!((grid.at([0.25, 0.5], &s) - 1.75).abs() < 1e-12);
        assert_eq!(grid.at([-1.0, 5.0], &s), 3.0);
    }

    #[test]
    fn the_quadrature_weighs_the_circle_by_area() {
        // The mean of r² over a disc of radius R is R²/2.
        let s = circle(2.0);
        let m = s.mean(300, |[y, z]| (y - 0.3).powi(2) + (z + 0.2).powi(2));
        assert!((m - 2.0).abs() < 1e-4, "mean r² {m}");
    }

    #[test]
    fn table_interpolates_and_holds_its_ends() {
        let pts = [[0.0, 1.0], [1.0, 3.0], [2.0, 3.0]];
        assert_eq!(interpolate(&pts, -1.0), 1.0);
        assert_eq!(interpolate(&pts, 0.5), 2.0);
        assert_eq!(interpolate(&pts, 1.5), 3.0);
        assert_eq!(interpolate(&pts, 9.0), 3.0);
    }

    #[test]
    fn time_functions() {
        let ramp = TimeFunction::Ramp { duration_s: 2.0 };
        assert_eq!(ramp.at(0.0), 0.0);
        assert!((ramp.at(1.0) - 0.5).abs() < 1e-12);
        assert_eq!(ramp.at(3.0), 1.0);
        let s = TimeFunction::Sinusoid {
            amplitude_ratio: 0.2,
            period_s: 4.0,
        };
        assert!((s.at(1.0) - 1.2).abs() < 1e-12);
        assert_eq!(s.range(), (0.8, 1.2));
    }
}
