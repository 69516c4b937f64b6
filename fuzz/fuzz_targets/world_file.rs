//! Any bytes handed to the world-file reader: it refuses or accepts, never panics, and whatever
//! it accepts encodes back to a file it accepts again with the same contents.
#![no_main]

use libfuzzer_sys::fuzz_target;
use strata::save::format;

fuzz_target!(|data: &[u8]| {
    if let Ok(world) = format::decode(data) {
        let again = format::encode(&world.header, world.chunks.iter().map(|(c, p)| (*c, p))).expect("a header it read encodes");
        assert_eq!(format::decode(&again).as_ref(), Ok(&world));
    }
});
