//! The Turbo colormap.

/// Maps `t` in `[0, 1]` to an sRGB colour of Google's Turbo colormap, using
/// the standard degree-5 polynomial approximation by Anton Mikhailov (2019).
///
/// `t` is clamped to `[0, 1]`; NaN maps like 0. `turbo(0.0)` is the dark
/// blue-violet end, `turbo(1.0)` the dark red end.
#[must_use]
pub fn turbo(t: f32) -> [u8; 3] {
    const R: [f64; 6] = [
        0.135_721_38,
        4.615_392_60,
        -42.660_322_58,
        132.131_082_34,
        -152.942_393_96,
        59.286_379_43,
    ];
    const G: [f64; 6] = [
        0.091_402_61,
        2.194_188_39,
        4.842_966_58,
        -14.185_033_33,
        4.277_298_57,
        2.829_566_04,
    ];
    const B: [f64; 6] = [
        0.106_673_30,
        12.641_946_08,
        -60.582_048_36,
        110.362_767_71,
        -89.903_109_12,
        27.348_249_73,
    ];
    let x = if t.is_nan() {
        0.0
    } else {
        f64::from(t.clamp(0.0, 1.0))
    };
    // Horner's scheme over the coefficients, highest power first.
    let eval = |c: &[f64; 6]| {
        let v = c.iter().rev().fold(0.0, |acc, &k| acc * x + k);
        // Clamped to [0, 255] first, so the cast cannot truncate.
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    [eval(&R), eval(&G), eval(&B)]
}

#[cfg(test)]
mod tests {
    use super::turbo;

    #[test]
    fn ends_and_middle() {
        // Reference values of the polynomial at 0, 0.5 and 1.
        assert_eq!(turbo(0.0), [35, 23, 27]);
        assert_eq!(turbo(-3.0), turbo(0.0));
        assert_eq!(turbo(f32::NAN), turbo(0.0));
        assert_eq!(turbo(4.0), turbo(1.0));
        let [r, g, b] = turbo(0.5);
        assert!(
            g > 200 && g > r && g > b,
            "middle of Turbo is green: {r} {g} {b}"
        );
        let [r, g, b] = turbo(1.0);
        assert!(r > g && r > b, "top of Turbo is red: {r} {g} {b}");
    }
}
