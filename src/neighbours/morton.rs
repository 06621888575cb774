//! Morton (Z-order) keys of cell coordinates.
//!
//! The key interleaves the bits of the cell coordinates (x in bit 0, y in bit 1, z in bit 2,
//! then the next bit of each), so that cells close along the curve are close in space. Up to
//! 32 bits per axis in 2D and 21 in 3D fit in a `u64`; higher bits are dropped, which only
//! degrades locality for grids of more than two million cells along an axis.

/// Interleaves the bits of `c` (2 or 3 coordinates) into a Morton key.
#[inline]
pub fn morton_key<const D: usize>(c: &[usize; D]) -> u64 {
    let bits = 64 / D as u32;
    let mut key = 0u64;
    for b in 0..bits {
        for (a, &v) in c.iter().enumerate() {
            key |= (((v as u64) >> b) & 1) << (b as usize * D + a);
        }
    }
    key
}

#[cfg(test)]
mod tests {
    use super::morton_key;

    #[test]
    fn interleaves_bits() {
        assert_eq!(morton_key(&[0usize, 0]), 0);
        assert_eq!(morton_key(&[1usize, 0]), 1);
        assert_eq!(morton_key(&[0usize, 1]), 2);
        assert_eq!(morton_key(&[3usize, 3]), 15);
        assert_eq!(morton_key(&[1usize, 1, 1]), 7);
        assert_eq!(morton_key(&[2usize, 0, 0]), 8);
    }
}
