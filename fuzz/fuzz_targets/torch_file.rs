#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| regseg_fuzz::torch_file(data));
