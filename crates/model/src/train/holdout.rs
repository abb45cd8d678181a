//! Fine-tuning on a project's own accepted samples: the pool is the accepted samples of
//! the chosen splits, and a share of it is held out to validate (and pick the best
//! checkpoint by PGM). Which side a sample falls on is a function of the seed and its
//! token alone, so a sample stays on its side as the project grows: a model fine-tuned
//! again later is still validated on samples it never trained on.

use sha2::{Digest, Sha256};

use crate::data::{DataSample, Dataset};
use regseg_core::sample::Split;

/// The training and validation samples: the accepted samples of `splits`, `val_share`
/// (0 < share < 1) of them held out, at most `max` on each side.
pub fn hold_out(
    data: &Dataset,
    splits: &[Split],
    val_share: f64,
    seed: u64,
    max: Option<usize>,
) -> anyhow::Result<(Vec<DataSample>, Vec<DataSample>)> {
    anyhow::ensure!(
        val_share > 0.0 && val_share < 1.0,
        "the validation share must be between 0 and 1 (exclusive), not {val_share}"
    );
    let (mut train, mut val) = (Vec::new(), Vec::new());
    for s in data.samples.iter().filter(|s| splits.contains(&s.split)) {
        if side(seed, &s.token) < val_share {
            val.push(s.clone());
        } else {
            train.push(s.clone());
        }
    }
    let cap = max.unwrap_or(usize::MAX);
    train.truncate(cap);
    val.truncate(cap);
    Ok((train, val))
}

/// A number in [0, 1) from the seed and the token.
fn side(seed: u64, token: &str) -> f64 {
    let h = Sha256::new()
        .chain_update(seed.to_le_bytes())
        .chain_update(token.as_bytes())
        .finalize();
    let x = u64::from_le_bytes(h[..8].try_into().expect("8 bytes"));
    (x >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::MaskSource;

    fn sample(token: &str, split: Split) -> DataSample {
        DataSample {
            token: token.into(),
            split,
            image: "i.png".into(),
            mask: MaskSource::File {
                path: "m.png".into(),
            },
            command: "park".into(),
            category: regseg_core::category::Category::Other,
            frame: Default::default(),
        }
    }

    fn tokens(v: &[DataSample]) -> Vec<&str> {
        v.iter().map(|s| s.token.as_str()).collect()
    }

    #[test]
    fn a_share_is_held_out_and_each_sample_keeps_its_side_as_the_pool_grows() {
        let mut data = Dataset::default();
        for i in 0..1000 {
            let split = if i % 3 == 0 { Split::Val } else { Split::Train };
            data.samples.push(sample(&format!("t{i}"), split));
        }
        data.samples.push(sample("test-0", Split::Test));
        let both = [Split::Train, Split::Val];
        let (train, val) = hold_out(&data, &both, 0.2, 7, None).unwrap();
        assert_eq!(
            train.len() + val.len(),
            1000,
            "the test split is not in the pool"
        );
        assert!((150..250).contains(&val.len()), "{} held out", val.len());
        // Only the train split: the same samples held out, among those.
        let (_, val_train) = hold_out(&data, &[Split::Train], 0.2, 7, None).unwrap();
        let of_train: Vec<&str> = val
            .iter()
            .filter(|s| s.split == Split::Train)
            .map(|s| s.token.as_str())
            .collect();
        assert_eq!(tokens(&val_train), of_train);
        // More accepted samples later: every sample held out before still is.
        for i in 1000..1500 {
            data.samples.push(sample(&format!("t{i}"), Split::Train));
        }
        let (_, grown) = hold_out(&data, &both, 0.2, 7, None).unwrap();
        assert_eq!(tokens(&grown)[..val.len()], tokens(&val)[..]);
        // Another seed, another share held out.
        let (_, other) = hold_out(&data, &both, 0.2, 8, None).unwrap();
        assert_ne!(tokens(&other), tokens(&val));
        assert!(hold_out(&data, &both, 1.0, 7, None).is_err());
    }
}
