//! Fuzzes the .tif reader (TIFF strips): any input must give Ok or Err, never a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lut_tools::formats::Format;

fuzz_target!(|data: &[u8]| {
    let _ = Format::Tiff.read(data, "fuzz.tif");
});
