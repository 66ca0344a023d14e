//! Fuzz the MCAP reading path (used by info, resim, replay, recover): any bytes give
//! messages or an error, never a panic.
//! Run: cd fuzz && cargo fuzz run bag_read  (RUSTC_BOOTSTRAP=1 on a stable toolchain)
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = std::path::Path::new("fuzz-input.mcap");
    for strict in [true, false] {
        if let Ok((msgs, _, _)) = hypoid_bag::bag::read_bytes(data, p, strict) {
            for m in msgs.iter().take(64) {
                let _ = hypoid_bag::bag::decode::<hypoid_messages::hypoid_msgs::MeshForce>(&m.data);
            }
        }
    }
});
