//! What a model file learned from, for files written before the header said
//! (`Provenance::trained_on`): the one such file whose data we know, the demo model regseg
//! ships (`assets/models/demo.model`, trained on 2,400 synthetic scenes: docs/model.md,
//! "The shipped demo model"), known by its SHA-256; any other is "not recorded".

use sha2::{Digest, Sha256};

use regseg_core::imagery::Imagery;
use regseg_text::model_header::TrainedOn;

/// The shipped demo model's bytes: size (checked first, so other files are not hashed)
/// and SHA-256.
const SHIPPED_DEMO_LEN: usize = 32_978_376;
const SHIPPED_DEMO_SHA256: &str =
    "a7594a68d3f14b385ef2950095ccc31edc68ed14a4484836b21b09464a7e5675";

/// What the file of `bytes` learned from, when known though its header does not say.
pub fn known(bytes: &[u8]) -> Option<Vec<TrainedOn>> {
    if bytes.len() != SHIPPED_DEMO_LEN || hex::encode(Sha256::digest(bytes)) != SHIPPED_DEMO_SHA256
    {
        return None;
    }
    Some(vec![TrainedOn {
        data: "regseg's shipped demo model: 2,400 scenes of regseg synth".into(),
        imagery: Some(Imagery::Synthetic),
    }])
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_shipped_model_is_known_to_be_synthetic_only() {
        let path = crate::preannotate::shipped_demo_model();
        let bytes = std::fs::read(&path).unwrap();
        let header = regseg_text::model_header::Header::read(&bytes, &path).unwrap();
        // Retraining the shipped model: write trained_on into its header instead.
        let t = header
            .provenance
            .trained_on
            .or_else(|| super::known(&bytes))
            .expect("the shipped model's training data is known");
        assert_eq!(
            regseg_text::model_header::synthetic_only(Some(&t)),
            Some(true)
        );
        assert!(super::known(&bytes[1..]).is_none());
    }
}
