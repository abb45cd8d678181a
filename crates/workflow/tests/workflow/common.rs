//! The builders these tests share, from regseg-core's `testing` feature.

pub use regseg_core::test_fixtures::integration::{project_file, sample};
