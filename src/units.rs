//! Unit conversions at the edges. Everything inside the library is SI (m, kg, s, N, rad);
//! configs and the command line speak mm, degrees, rpm and µm.

/// Millimetres to metres.
pub const MM: f64 = 1e-3;
/// Micrometres to metres.
pub const UM: f64 = 1e-6;

/// Degrees to radians.
#[inline]
pub fn deg(x: f64) -> f64 {
    x.to_radians()
}

/// Revolutions per minute to hertz (revolutions per second).
#[inline]
pub fn rpm_to_hz(rpm: f64) -> f64 {
    rpm / 60.0
}

/// Involute function inv(x) = tan x − x (x in rad).
#[inline]
pub fn inv(x: f64) -> f64 {
    x.tan() - x
}
