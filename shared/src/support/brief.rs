//! Bounded one-line texts for status fields: the daemon's status carries
//! each event in [`BRIEF_LEN`] bytes, so every number and list here has a
//! bounded width and a brief line is never cut off. The full text of an
//! event (its `Display`) goes to the log.

/// The most bytes a brief line has: short enough for a status line, and
/// within babble-protocol's `TEXT_LEN` (the daemon's tests check it).
pub const BRIEF_LEN: usize = 120;

/// A distance in millimetres from metres, one decimal, at most 12 bytes:
/// "12.3 mm"; "> 1e6 mm" beyond a kilometre, "NaN mm" for none.
pub fn mm(m: f64) -> String {
    let v = m * 1e3;
    if v.is_nan() {
        "NaN mm".into()
    } else if v.abs() < 1e6 {
        format!("{v:.1} mm")
    } else if v > 0.0 {
        "> 1e6 mm".into()
    } else {
        "< -1e6 mm".into()
    }
}

/// A position (m) to 0.1 mm, each coordinate at most 9 bytes:
/// "[0.4123, -0.1000, 0.3000] m"; coordinates beyond ±1 km as "±big".
pub fn pos(x: &[f64]) -> String {
    let c: Vec<String> = x
        .iter()
        .map(|&v| {
            if v.abs() < 1e3 {
                format!("{v:.4}")
            } else if v.is_nan() {
                "NaN".into()
            } else if v > 0.0 {
                "+big".into()
            } else {
                "-big".into()
            }
        })
        .collect();
    format!("[{}] m", c.join(", "))
}

/// Goal indices, the first three and how many more: "3, 7, 9 (+12)".
pub fn list(goals: &[usize]) -> String {
    let head: Vec<String> = goals.iter().take(3).map(|g| g.to_string()).collect();
    let mut s = if head.is_empty() {
        "none".to_string()
    } else {
        head.join(", ")
    };
    if goals.len() > 3 {
        s.push_str(&format!(" (+{})", goals.len() - 3));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_are_bounded_at_any_value() {
        for v in [
            0.0,
            1.0,
            -1.0,
            999.9999,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
            -5e-324,
        ] {
            assert!(mm(v).len() <= 12, "{}", mm(v));
            assert!(pos(&[v, v, v]).len() <= 35, "{}", pos(&[v, v, v]));
        }
        assert_eq!(mm(0.01234), "12.3 mm");
        assert_eq!(pos(&[0.41234, -0.1, 0.3]), "[0.4123, -0.1000, 0.3000] m");
        assert_eq!(list(&[3, 7, 9, 1, 2]), "3, 7, 9 (+2)");
        assert_eq!(list(&[]), "none");
        let many: Vec<usize> = (usize::MAX - 999..=usize::MAX).collect();
        assert!(list(&many).len() <= 3 * 20 + 4 + 10, "{}", list(&many));
    }
}
