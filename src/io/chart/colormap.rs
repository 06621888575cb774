//! Colours of the particle images ([`super::ParticleImage`]).
//!
//! * Magnitudes (pressure, speed, density) use **viridis** (van der Walt & Smith, the
//!   matplotlib default): perceptually uniform, ordered in lightness from dark purple to
//!   yellow, readable by colour-blind viewers and in greyscale. One map for every continuous
//!   field, pressure included: a diverging map would need a meaningful centre, and the
//!   pressure of a weakly-compressible run has none in general (its background pressure is a
//!   free parameter).
//! * Categories (phases) use the Okabe–Ito palette of the line charts,
//!   [`super::palette_color`].
//! * Walls are a neutral grey, [`WALL_GREY`], outside both; non-finite values (a diverged
//!   run's last snapshot) are red, [`NON_FINITE_RED`], which viridis never produces.

/// Viridis sampled at 33 evenly spaced points of [0, 1] (from matplotlib 3.11's 256-entry
/// table, rounded to 8 bits); [`viridis`] interpolates linearly between them, within 2.5/255
/// of the full table.
const VIRIDIS: [[u8; 3]; 33] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x0D, 0x60],
    [0x48, 0x18, 0x6A],
    [0x48, 0x23, 0x74],
    [0x47, 0x2D, 0x7B],
    [0x45, 0x37, 0x81],
    [0x42, 0x40, 0x86],
    [0x3E, 0x49, 0x89],
    [0x3B, 0x52, 0x8B],
    [0x37, 0x5B, 0x8D],
    [0x33, 0x63, 0x8D],
    [0x2F, 0x6B, 0x8E],
    [0x2C, 0x72, 0x8E],
    [0x29, 0x7A, 0x8E],
    [0x26, 0x82, 0x8E],
    [0x23, 0x89, 0x8E],
    [0x21, 0x91, 0x8C],
    [0x1F, 0x98, 0x8B],
    [0x1F, 0xA0, 0x88],
    [0x22, 0xA7, 0x85],
    [0x28, 0xAE, 0x80],
    [0x32, 0xB6, 0x7A],
    [0x3F, 0xBC, 0x73],
    [0x4E, 0xC3, 0x6B],
    [0x5E, 0xC9, 0x62],
    [0x70, 0xCF, 0x57],
    [0x84, 0xD4, 0x4B],
    [0x98, 0xD8, 0x3E],
    [0xAD, 0xDC, 0x30],
    [0xC2, 0xDF, 0x23],
    [0xD8, 0xE2, 0x19],
    [0xEC, 0xE5, 0x1B],
    [0xFD, 0xE7, 0x25],
];

/// Colour of wall particles: a neutral grey, lighter than the dark end of viridis and darker
/// than its light end.
pub const WALL_GREY: [u8; 3] = [0xA0, 0xA0, 0xA0];

/// Colour of particles whose value is NaN or infinite.
pub const NON_FINITE_RED: [u8; 3] = [0xE0, 0x1A, 0x1C];

/// Viridis at `t` in [0, 1] (0 dark purple `#440154`, 1 yellow `#fde725`); `t` outside is
/// clamped, NaN gives the low end.
pub fn viridis(t: f64) -> [u8; 3] {
    let last = VIRIDIS.len() - 1;
    let u = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * last as f64;
    let i = (u.floor() as usize).min(last - 1);
    let f = u - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    std::array::from_fn(|k| {
        (f64::from(a[k]) + (f64::from(b[k]) - f64::from(a[k])) * f)
            .round()
            .clamp(0.0, 255.0) as u8
    })
}
