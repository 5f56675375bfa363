//! Fuzzes recipe JSON: parse, compile and (when it compiles) bake at size 5. Any input must give
//! Ok or Err, never a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lut_tools::recipe::Recipe;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(recipe) = Recipe::from_json(text, "fuzz.json") else {
        return;
    };
    if recipe.compile().is_ok() {
        let _ = lut_tools::bake::bake(&recipe, 5);
    }
});
