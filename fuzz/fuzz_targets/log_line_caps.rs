#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| regseg_fuzz::log_line_caps(data));
