//! Fuzz target: the electric-machine RON loader (seeds in fuzz/corpus/machine, dictionary fuzz/dict/ron.dict).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The loaders take text; invalid UTF-8 is the reader's error, not the parser's.
    if let Ok(text) = std::str::from_utf8(data) {
        let source = Path::new("fuzz");
        let _ = lifedrive_powertrain::ElectricMachine::from_ron_str_with(text, source, lifedrive_powertrain::LoadOptions::allowing_implausible());
    }
});
