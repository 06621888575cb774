//! Fixed-size text fields (`phase_names`, `participant`, `message`, `last_error`).
//!
//! A text field holds UTF-8, padded with NUL bytes to its size; a text that fills the field has
//! no terminator. Every byte after the first NUL must be NUL too, so that a field has exactly one
//! reading.

/// Why a text field cannot be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextError {
    /// The bytes before the first NUL are not UTF-8.
    InvalidUtf8,
    /// A non-NUL byte follows the first NUL.
    BytesAfterNul,
}

impl core::fmt::Display for TextError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            TextError::InvalidUtf8 => "text is not valid UTF-8",
            TextError::BytesAfterNul => "text has non-NUL bytes after its end",
        })
    }
}

impl std::error::Error for TextError {}

/// The text stored in `field`.
///
/// ```
/// use pipesph_interfaces::text::{read_text, write_text};
/// let mut field = [0u8; 16];
/// write_text(&mut field, "water");
/// assert_eq!(read_text(&field), Ok("water"));
/// ```
pub fn read_text(field: &[u8]) -> Result<&str, TextError> {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    if field[end..].iter().any(|&b| b != 0) {
        return Err(TextError::BytesAfterNul);
    }
    core::str::from_utf8(&field[..end]).map_err(|_| TextError::InvalidUtf8)
}

/// Writes `text` into `field`, NUL-padded; a text longer than the field is cut at the last
/// character boundary that fits. Returns whether all of `text` was written.
pub fn write_text(field: &mut [u8], text: &str) -> bool {
    let mut n = text.len().min(field.len());
    while !text.is_char_boundary(n) {
        n -= 1;
    }
    field[..n].copy_from_slice(&text.as_bytes()[..n]);
    field[n..].fill(0);
    n == text.len()
}

/// A text field of `N` bytes holding `text` (cut to fit, see [`write_text`]).
pub fn text_field<const N: usize>(text: &str) -> [u8; N] {
    let mut field = [0u8; N];
    write_text(&mut field, text);
    field
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_full_and_empty() {
        let field: [u8; 5] = text_field("abcde");
        assert_eq!(read_text(&field), Ok("abcde"));
        let field: [u8; 5] = text_field("");
        assert_eq!(read_text(&field), Ok(""));
    }

    #[test]
    fn long_text_is_cut_at_a_character_boundary() {
        let mut field = [0xffu8; 4];
        assert!(!write_text(&mut field, "aäö"));
        assert_eq!(read_text(&field), Ok("aä"));
        assert_eq!(field[3], 0);
    }

    #[test]
    fn garbage_is_an_error() {
        assert_eq!(read_text(&[b'a', 0, b'b']), Err(TextError::BytesAfterNul));
        assert_eq!(read_text(&[0xff, 0xfe, 0]), Err(TextError::InvalidUtf8));
    }
}
