//! Reasons that fit their [`Text`](crate::Text) whole: numbers in a bounded
//! width, so that no value, however large or small, cuts a reason off.

use std::fmt;

/// A number (metres, radians, or a plain value) printed in at most 14
/// characters: up to six decimals between 10⁻³ and 10⁶ in magnitude
/// (trailing zeros dropped), else in scientific notation with four
/// significant digits; `NaN`, `inf` and `-inf` as such. Rust's own `{}`
/// prints every digit (1e300 as 301 of them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if !v.is_finite() || v == 0.0 {
            write!(f, "{v}")
        } else if (1e-3..1e6).contains(&a) {
            let s = format!("{v:.6}");
            let s = s.trim_end_matches('0').trim_end_matches('.');
            f.write_str(s)
        } else {
            write!(f, "{v:.3e}")
        }
    }
}

/// The longest text [`Num`] prints (characters).
pub const NUM_WIDTH: usize = 14;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_bounded_and_readable() {
        for (v, s) in [
            (0.5, "0.5"),
            (-1.25, "-1.25"),
            (0.1234567, "0.123457"),
            (2.0, "2"),
            (0.0, "0"),
            (1e300, "1.000e300"),
            (-1.2345678e-300, "-1.235e-300"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
            (999_999.999_999, "999999.999999"),
        ] {
            assert_eq!(Num(v).to_string(), s);
        }
        let worst = [
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            -5e-324,
            -999_999.999_999_4,
            -0.001_000_1,
            -123_456.789_012_345,
        ];
        for v in worst {
            let s = Num(v).to_string();
            assert!(
                s.len() <= NUM_WIDTH,
                "{v:e} printed as {s} ({} chars)",
                s.len()
            );
        }
    }
}
