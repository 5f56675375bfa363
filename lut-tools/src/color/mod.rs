//! Colour maths shared by baking, applying and checking.

pub mod delta_e;
pub mod fastmath;
pub mod srgb;
