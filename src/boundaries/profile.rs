//! Prescribed inflow profiles u(y) and their time factors f(t) (method.md F.2, J.3).
//!
//! The profile coordinate is the wall-normal axis y; the walls sit at `y0` and `y0 + H`
//! (η = (y − y0)/H). Every profile is a function of η and a bulk velocity U:
//!
//! ```text
//! uniform     u = U
//! parabolic   u = 6 U η (1 − η)                         (plane Poiseuille, bulk U)
//! power law   u = U (n + 1)/n · (1 − |2η − 1|)^(1/n)    (bulk U in a plane channel)
//! log law     u⁺ = y⁺ (y⁺ < 11.06), (1/κ) ln y⁺ + B (κ = 0.41, B = 5.2), y⁺ = y_w u_τ/ν,
//!             y_w the distance to the nearer wall, u_τ by bisection so that the bulk is U
//! table       piecewise linear through (y, u) points, held constant beyond the ends
//! ```
//!
//! The time factor multiplies the whole profile: constant, a smooth ramp ½(1 − cos πt/T) to 1,
//! a sinusoid 1 + a sin(2πt/T), or a piecewise-linear table.

/// von Kármán constant κ of the log law.
pub const KARMAN: f64 = 0.41;
/// Additive constant B of the log law (smooth wall).
pub const LOG_LAW_B: f64 = 5.2;
/// y⁺ where the viscous sublayer u⁺ = y⁺ meets the log law (continuous there).
pub const SUBLAYER_Y_PLUS: f64 = 11.06;

/// An axial velocity profile over the channel height.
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
    /// Piecewise linear through (y [m], u [m/s]).
    Table {
        /// Points with increasing y.
        points: Vec<[f64; 2]>,
    },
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

/// Bulk velocity of the log law over a channel of height `height_m` [m/s].
fn log_law_bulk(height_m: f64, u_tau: f64, nu: f64) -> f64 {
    let dy = height_m / BULK_SAMPLES as f64;
    (0..BULK_SAMPLES)
        .map(|k| {
            let y = (k as f64 + 0.5) * dy;
            log_law(y.min(height_m - y), u_tau, nu)
        })
        .sum::<f64>()
        / BULK_SAMPLES as f64
}

/// u_τ [m/s] whose log law has bulk velocity `mean_m_s` in a channel of height `height_m`
/// (bisection; the bulk is monotone in u_τ).
pub fn log_law_friction_velocity(mean_m_s: f64, height_m: f64, nu: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, mean_m_s.max(f64::MIN_POSITIVE));
    while log_law_bulk(height_m, hi, nu) < mean_m_s {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if log_law_bulk(height_m, mid, nu) < mean_m_s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

impl VelocityProfile {
    /// u [m/s] at height `y_m` in a channel with walls at `y0_m` and `y0_m + height_m`.
    pub fn at(&self, y_m: f64, y0_m: f64, height_m: f64) -> f64 {
        let eta = ((y_m - y0_m) / height_m).clamp(0.0, 1.0);
        match self {
            VelocityProfile::Uniform { velocity_m_s } => *velocity_m_s,
            VelocityProfile::Parabolic { mean_velocity_m_s } => {
                6.0 * mean_velocity_m_s * eta * (1.0 - eta)
            }
            VelocityProfile::PowerLaw {
                mean_velocity_m_s,
                exponent,
            } => {
                mean_velocity_m_s * (exponent + 1.0) / exponent
                    * (1.0 - (2.0 * eta - 1.0).abs()).powf(1.0 / exponent)
            }
            VelocityProfile::LogLaw {
                friction_velocity_m_s,
                kinematic_viscosity_m2_s,
            } => {
                let y_wall = eta.min(1.0 - eta) * height_m;
                log_law(y_wall, *friction_velocity_m_s, *kinematic_viscosity_m2_s)
            }
            VelocityProfile::Table { points } => interpolate(points, y_m),
        }
    }

    /// Smallest and largest u over the channel [m/s] (sampled on 1000 points and the table's).
    pub fn range(&self, y0_m: f64, height_m: f64) -> (f64, f64) {
        let mut ys: Vec<f64> = (0..=1000)
            .map(|k| y0_m + height_m * k as f64 / 1000.0)
            .collect();
        if let VelocityProfile::Table { points } = self {
            ys.extend(points.iter().map(|p| p[0]));
        }
        ys.iter()
            .map(|&y| self.at(y, y0_m, height_m))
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

/// One inflow frame from a coupled partner, valid at `t_s`: points across the channel with
/// increasing y (from the domain's lower corner) [m], axial velocity [m/s], gauge pressure
/// [Pa] and the volume fraction of each phase.
#[derive(Clone, Debug, PartialEq)]
pub struct InflowFrame {
    /// Time the frame is valid at [s].
    pub t_s: f64,
    /// Point heights [m], strictly increasing.
    pub y_m: Vec<f64>,
    /// Axial velocity [m/s].
    pub u_m_s: Vec<f64>,
    /// Gauge pressure [Pa] (recorded, not imposed).
    pub p_gauge_pa: Vec<f64>,
    /// Volume fraction of each phase.
    pub alpha: Vec<[f64; crate::physics::MAX_PHASES]>,
}

impl InflowFrame {
    /// Piecewise-linear interpolation of `values` at `y_m`, held constant beyond the ends.
    fn at(&self, values: impl Fn(usize) -> f64, y_m: f64) -> f64 {
        let y = &self.y_m;
        match y.len() {
            0 => 0.0,
            1 => values(0),
            n => {
                if y_m <= y[0] {
                    return values(0);
                }
                if y_m >= y[n - 1] {
                    return values(n - 1);
                }
                let j = y.partition_point(|&v| v <= y_m).clamp(1, n - 1);
                let s = (y_m - y[j - 1]) / (y[j] - y[j - 1]);
                values(j - 1) * (1.0 - s) + values(j) * s
            }
        }
    }

    /// Axial velocity at `y_m` [m/s].
    pub fn velocity(&self, y_m: f64) -> f64 {
        self.at(|k| self.u_m_s[k], y_m)
    }

    /// Volume fraction of `phase` at `y_m`.
    pub fn fraction(&self, phase: usize, y_m: f64) -> f64 {
        self.at(|k| self.alpha[k][phase], y_m)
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

    /// Axial velocity at (y, t) [m/s].
    pub fn velocity(&self, y_m: f64, t_s: f64) -> f64 {
        let w = self.weight(t_s);
        (1.0 - w) * self.before.velocity(y_m) + w * self.after.velocity(y_m)
    }

    /// The phase with the largest volume fraction at (y, t), among the first `phases`.
    pub fn phase(&self, y_m: f64, t_s: f64, phases: usize) -> u8 {
        let w = self.weight(t_s);
        (0..phases.min(crate::physics::MAX_PHASES))
            .map(|k| {
                let a = (1.0 - w) * self.before.fraction(k, y_m) + w * self.after.fraction(k, y_m);
                (k, a)
            })
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
            .map_or(0, |(k, _)| k as u8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bulk(profile: &VelocityProfile, height: f64) -> f64 {
        let n = 20_000;
        (0..n)
            .map(|k| profile.at((k as f64 + 0.5) * height / n as f64, 0.0, height))
            .sum::<f64>()
            / n as f64
    }

    #[test]
    fn every_analytic_profile_has_its_bulk_velocity() {
        let h = 0.2;
        let u_tau = log_law_friction_velocity(2.0, h, 1e-6);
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
            let b = bulk(&p, h);
            assert!((b - 2.0).abs() < 2e-3, "{p:?}: bulk {b}");
        }
        // Re = 4e5 on the full height: u_τ/U about 0.04 (Dean: c_f ≈ 0.0033).
        assert!((0.03..0.05).contains(&(u_tau / 2.0)), "u_tau {u_tau}");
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
