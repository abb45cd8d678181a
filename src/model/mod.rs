//! The thin layer over tch (libtorch). Core code never sees tch types.

pub mod device;
