//! Closed forms for the stress table (Howell's catalogue). The integration tests compute
//! their own copies in `tests/support/howell.rs`, so the engine never checks itself.

use std::f64::consts::PI;

/// Directly opposed parallel rectangles `a × b` at distance `c` (Howell C-11).
pub fn parallel_rectangles(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (x1, y1) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    2.0 / (PI * x * y)
        * (libm::log((x1 * x1 * y1 * y1 / (1.0 + x * x + y * y)).sqrt())
            + x * y1 * libm::atan(x / y1)
            + y * x1 * libm::atan(y / x1)
            - x * libm::atan(x)
            - y * libm::atan(y))
}

/// From a `w × l` rectangle to an `h × l` rectangle at a right angle sharing the edge of
/// length `l` (Howell C-14).
pub fn perpendicular_rectangles(w: f64, h: f64, l: f64) -> f64 {
    let (w, h) = (w / l, h / l);
    let (w2, h2) = (w * w, h * h);
    let s = (w2 + h2).sqrt();
    let log_term = libm::log((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2))
        + w2 * libm::log(w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2)))
        + h2 * libm::log(h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2)));
    1.0 / (PI * w)
        * (w * libm::atan(1.0 / w) + h * libm::atan(1.0 / h) - s * libm::atan(1.0 / s)
            + 0.25 * log_term)
}
