//! Fuzzes what an upload without a named format goes through: sniff the content, then read it
//! with the format found. Any input must give Ok or Err, never a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lut_tools::formats::Format;

fuzz_target!(|data: &[u8]| {
    if let Some(format) = Format::sniff(data) {
        let _ = format.read(data, "fuzz.upload");
    }
});
