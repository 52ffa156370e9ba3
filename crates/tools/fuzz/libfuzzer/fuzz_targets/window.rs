//! libFuzzer entry for pia-fuzz's `window` target: a panic or a broken oracle is a crash.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Err(broken) = pia_fuzz::Target::Window.run(data) {
        panic!("oracle broken: {broken}");
    }
});
