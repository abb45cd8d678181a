//! Does the language matter? Two checks beside the paper's metrics:
//! - the command swap: each sample's command replaced by another command of the same image
//!   (evaluated against the original ground truth): a model that ignores the words loses
//!   nothing, one that reads them falls;
//! - the two-command test: on images with two commands whose regions differ, how often
//!   the two predicted maxima land each in its own region (and not in the other's).
//!
//! Samples share an image when their image files have the same bytes (Talk2Car keeps one
//! copy per command).

use std::collections::BTreeMap;

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::eval::SampleOutcome;
use super::train::data::DataSample;

/// Sample indices grouped by image content, groups in first-seen order.
pub fn same_image_groups(samples: &[DataSample]) -> anyhow::Result<Vec<Vec<usize>>> {
    let mut by_hash: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let mut order = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let bytes = std::fs::read(&s.image)
            .map_err(|e| anyhow::anyhow!("{}: cannot read the image: {e}", s.image.display()))?;
        let h = hex::encode(Sha256::digest(&bytes));
        let group = by_hash.entry(h.clone()).or_default();
        if group.is_empty() {
            order.push(h);
        }
        group.push(i);
    }
    Ok(order
        .into_iter()
        .filter_map(|h| by_hash.remove(&h))
        .collect())
}

/// The samples with commands rotated within each image (sample k of a group gets the
/// command of sample k + 1); samples whose image has no other, different command are left
/// out. Returns the swapped samples and how many were left out.
pub fn swap_commands(samples: &[DataSample], groups: &[Vec<usize>]) -> (Vec<DataSample>, usize) {
    let mut out = Vec::new();
    let mut left_out = 0;
    for g in groups {
        let distinct = g
            .iter()
            .map(|&i| samples[i].command.as_str())
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        if distinct < 2 {
            left_out += g.len();
            continue;
        }
        for (k, &i) in g.iter().enumerate() {
            // The next sample with a different command (there is one: distinct >= 2).
            let other = (1..g.len())
                .map(|d| g[(k + d) % g.len()])
                .find(|&j| samples[j].command != samples[i].command)
                .expect("a group with two distinct commands");
            let mut s = samples[i].clone();
            s.command = samples[other].command.clone();
            out.push(s);
        }
    }
    (out, left_out)
}

/// The two-command test's result.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PairReport {
    /// Pairs of samples on one image with different commands whose regions differ
    /// (IoU below 0.5).
    pub pairs: usize,
    /// Pairs where each maximum lies in its own region and outside the other's.
    pub both_separated: usize,
    pub rate: Option<f64>,
}

/// Runs the two-command test on the outcomes of an evaluation of `samples` (every
/// distinct pair within an image group).
pub fn two_command_pairs(
    samples: &[DataSample],
    groups: &[Vec<usize>],
    outcomes: &[SampleOutcome],
) -> PairReport {
    let by_index: BTreeMap<usize, &SampleOutcome> = outcomes.iter().map(|o| (o.index, o)).collect();
    let mut r = PairReport::default();
    for g in groups {
        for (a_pos, &a) in g.iter().enumerate() {
            for &b in &g[a_pos + 1..] {
                if samples[a].command == samples[b].command {
                    continue;
                }
                let (Some(oa), Some(ob)) = (by_index.get(&a), by_index.get(&b)) else {
                    continue;
                };
                if region_iou(oa, ob) >= 0.5 {
                    continue;
                }
                r.pairs += 1;
                let own_a = oa.in_gt(oa.argmax) && !ob.in_gt(oa.argmax);
                let own_b = ob.in_gt(ob.argmax) && !oa.in_gt(ob.argmax);
                r.both_separated += (own_a && own_b) as usize;
            }
        }
    }
    r.rate = (r.pairs > 0).then(|| r.both_separated as f64 / r.pairs as f64);
    r
}

fn region_iou(a: &SampleOutcome, b: &SampleOutcome) -> f64 {
    let (mut i, mut u) = (0u64, 0u64);
    for (x, y) in a.gt_bits.iter().zip(&b.gt_bits) {
        i += (x & y).count_ones() as u64;
        u += (x | y).count_ones() as u64;
    }
    if u == 0 { 1.0 } else { i as f64 / u as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::data::MaskSource;
    use regseg_core::category::Category;
    use regseg_core::sample::Split;

    fn sample(i: usize, command: &str) -> DataSample {
        DataSample {
            token: format!("t{i}"),
            split: Split::Test,
            image: format!("img{i}.jpg").into(),
            mask: MaskSource::File {
                path: "m.png".into(),
            },
            command: command.into(),
            category: Category::StopPark,
            frame: Default::default(),
        }
    }

    fn outcome(index: usize, argmax: usize, gt: &[usize]) -> SampleOutcome {
        let mut gt_bits = vec![0u64; 1];
        for &p in gt {
            gt_bits[0] |= 1 << p;
        }
        SampleOutcome {
            index,
            argmax,
            hit: gt.contains(&argmax),
            gt_rank: 0,
            gt_bits,
        }
    }

    #[test]
    fn swaps_within_an_image_and_leaves_lone_commands_out() {
        let s = vec![
            sample(0, "park behind the van"),
            sample(1, "follow the bus"),
            sample(2, "turn left"),
            sample(3, "stop here"),
        ];
        let groups = vec![vec![0, 1], vec![2], vec![3]];
        let (swapped, left) = swap_commands(&s, &groups);
        assert_eq!(left, 2);
        assert_eq!(swapped.len(), 2);
        assert_eq!(swapped[0].token, "t0");
        assert_eq!(swapped[0].command, "follow the bus");
        assert_eq!(swapped[1].command, "park behind the van");
    }

    #[test]
    fn a_pair_counts_when_each_maximum_is_in_its_own_region_only() {
        let s = vec![sample(0, "a"), sample(1, "b"), sample(2, "c")];
        let groups = vec![vec![0, 1, 2]];
        // 0 and 1 separated; 2's region equals 0's (not a pair with 0); 1-2 pair: 2 points
        // into 1's region, a miss.
        let o = vec![
            outcome(0, 3, &[2, 3]),
            outcome(1, 10, &[10, 11]),
            outcome(2, 10, &[2, 3]),
        ];
        let r = two_command_pairs(&s, &groups, &o);
        assert_eq!(r.pairs, 2);
        assert_eq!(r.both_separated, 1);
        assert_eq!(r.rate, Some(0.5));
    }
}
