//! Fuzzes the ASC CDL reader (.cc/.ccc/.cdl to a recipe), then compiles what it reads: any input
//! must give Ok or Err, never a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lut_tools::recipe::asc_cdl;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(recipe) = asc_cdl::read(text, None) {
            let _ = recipe.compile();
        }
    }
});
