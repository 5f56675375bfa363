//! The scenes that ship with Kiln, compiled in.

/// `default` uses every feature in one view; `minimal` is one lit sphere on a plane.
pub const BUILTIN_NAMES: [&str; 2] = ["default", "minimal"];

pub fn builtin(name: &str) -> Option<&'static str> {
    match name {
        "default" => Some(include_str!("../../scenes/default.json")),
        "minimal" => Some(include_str!("../../scenes/minimal.json")),
        _ => None,
    }
}
