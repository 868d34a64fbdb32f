#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| navchain_fuzz::parsers::robot_api(data));
