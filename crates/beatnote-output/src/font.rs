//! A tiny built-in 5x7 bitmap font for scale-bar labels.
//!
//! Covers what length labels need: `0-9 . - + m u` and space. Any other
//! character is drawn as `?`.

/// Glyph width in font pixels.
pub(crate) const GLYPH_W: usize = 5;
/// Glyph height in font pixels.
pub(crate) const GLYPH_H: usize = 7;
/// Horizontal advance per character in font pixels (glyph plus one gap).
pub(crate) const ADVANCE: usize = GLYPH_W + 1;

/// Rows top to bottom; bit 4 is the leftmost pixel.
fn glyph(c: char) -> [u8; GLYPH_H] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        'm' => [0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11],
        'u' => [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D],
        ' ' => [0x00; GLYPH_H],
        _ => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04],
    }
}

/// Width in output pixels of `text` drawn at integer `scale` (no trailing gap).
pub(crate) fn text_width(text: &str, scale: usize) -> usize {
    let n = text.chars().count();
    if n == 0 { 0 } else { (n * ADVANCE - 1) * scale }
}

/// Calls `plot(x, y)` for every lit output pixel of `text` with its top-left
/// corner at `(x0, y0)`, each font pixel drawn as a `scale`x`scale` block.
pub(crate) fn render(
    text: &str,
    x0: usize,
    y0: usize,
    scale: usize,
    mut plot: impl FnMut(usize, usize),
) {
    for (i, c) in text.chars().enumerate() {
        let gx = x0 + i * ADVANCE * scale;
        for (row, bits) in glyph(c).iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (0x10 >> col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        plot(gx + col * scale + dx, y0 + row * scale + dy);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bitmap(text: &str, scale: usize) -> Vec<Vec<bool>> {
        let mut b = vec![vec![false; text_width(text, scale)]; GLYPH_H * scale];
        render(text, 0, 0, scale, |x, y| b[y][x] = true);
        b
    }

    #[test]
    fn every_label_character_has_a_distinct_glyph() {
        let chars = "0123456789.-+mu";
        for (i, a) in chars.chars().enumerate() {
            assert_ne!(glyph(a), [0; GLYPH_H], "{a} is blank");
            assert_ne!(glyph(a), glyph('?'), "{a} falls back to ?");
            for b in chars.chars().skip(i + 1) {
                assert_ne!(glyph(a), glyph(b), "{a} and {b} look alike");
            }
        }
    }

    #[test]
    fn renders_one() {
        let rows: Vec<String> = bitmap("1", 1)
            .iter()
            .map(|r| r.iter().map(|&on| if on { '#' } else { '.' }).collect())
            .collect();
        assert_eq!(
            rows,
            [
                "..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."
            ]
        );
    }

    #[test]
    fn scale_and_advance() {
        assert_eq!(text_width("", 3), 0);
        assert_eq!(text_width("12", 1), 11);
        assert_eq!(text_width("12", 2), 22);
        let b = bitmap("-", 2);
        // The dash is row 3 of the glyph: output rows 6 and 7, all 10 columns.
        for (y, row) in b.iter().enumerate() {
            assert_eq!(row.iter().all(|&on| on), y == 6 || y == 7, "row {y}");
        }
    }
}
