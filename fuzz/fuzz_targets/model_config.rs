#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| regseg_fuzz::model_config(data));
