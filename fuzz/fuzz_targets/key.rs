//! The key file (hex text) and the key itself.
#![no_main]

use adap_rpf::wire::auth::{MAX_KEY, MIN_KEY};
use adap_rpf::wire::Key;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(k) = Key::from_hex(text) {
            let t = text.trim();
            assert!(t.len() / 2 >= MIN_KEY && t.len() / 2 <= MAX_KEY);
            let tag = k.tag(data);
            assert!(k.verify(data, &tag));
        }
    }
    let _ = Key::new(data);
});
