//! Synthetic front-camera driving scenes with exactly known navigable regions.
