//! The recipe input domain's bounds: a leaf, so that formats that default to it and recipe
//! validation that bounds it both depend on this rather than on each other.

/// Upper end of the sRGB-encoded input range when a recipe or a file does not say (the talk's
/// 0–2 LUT input).
pub const DEFAULT_INPUT_MAX: f64 = 2.0;

/// The largest `domain.max` a recipe may ask for. The web UI gets it from the server's
/// `GET /api/settings`.
pub const INPUT_MAX_LIMIT: f64 = 16.0;
