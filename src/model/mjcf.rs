//! Small helpers for writing MJCF text: number formatting (shortest round-trip decimal, so
//! the XML carries exactly the values of the Rust tables) and indentation.

/// One number.
pub(crate) fn f(x: f64) -> String {
    // `{}` prints the shortest decimal that round-trips; normalise -0 for readability.
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x}")
    }
}

/// A 3-vector, space separated.
pub(crate) fn v3(a: [f64; 3]) -> String {
    format!("{} {} {}", f(a[0]), f(a[1]), f(a[2]))
}

/// A quaternion `(w, x, y, z)`, space separated.
pub(crate) fn v4(a: [f64; 4]) -> String {
    format!("{} {} {} {}", f(a[0]), f(a[1]), f(a[2]), f(a[3]))
}

/// Indentation for nesting depth `depth`.
pub(crate) fn ind(depth: usize) -> String {
    "  ".repeat(depth)
}
