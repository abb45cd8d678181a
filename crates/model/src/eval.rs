//! Evaluation: a model over samples with ground truth -> the paper's metrics
//! (`core::metrics::Evaluator`: PGM, Recall@k, overall IoU, the centre baseline, by
//! category and command length), on the S x S (448 x 448) probability map against the
//! ground truth resized to S x S by nearest neighbour. Batches are decoded ahead on the
//! loader thread; the metrics of a batch are measured in parallel (rayon).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use tch::{Device, Kind, Tensor};

use super::data::{Batch, DataSample, Loader, PlanItem, SkipImage};
use super::features::FeatureStore;
use super::model_file::Model;
use super::net::bce_with_logits_loss;
use super::predict::Segmenter;
use super::preprocess::{self, EncodedCommand};
use regseg_core::metrics::{DEFAULT_KS, EvalReport, Evaluator, SampleInput};
use regseg_text::config::Preprocessing;
use regseg_text::vocab::Vocabulary;

#[derive(Clone, Debug)]
pub struct EvalOptions {
    pub batch: usize,
    /// IoU threshold.
    pub threshold: f32,
    /// Batches decoded ahead.
    pub prefetch: usize,
    /// Raised, the evaluation stops after the batch at hand with [`Cancelled`].
    pub cancel: Option<Arc<AtomicBool>>,
}

/// The error of an evaluation stopped by its cancel flag.
#[derive(Debug, thiserror::Error)]
#[error("the evaluation was cancelled")]
pub struct Cancelled;

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            batch: 8,
            threshold: regseg_core::metrics::DEFAULT_THRESHOLD,
            prefetch: 2,
            cancel: None,
        }
    }
}

/// What an evaluation measured.
#[derive(Clone, Debug)]
pub struct EvalResult {
    pub report: EvalReport,
    /// Mean BCE-with-logits loss per sample (NaN when the model gives no logits).
    pub loss: f64,
    pub samples: usize,
    /// Wall seconds, loading included.
    pub seconds: f64,
    /// One per sample, in the order given: where the model pointed and how badly it
    /// missed (for the worst-first list and the two-command test).
    pub outcomes: Vec<SampleOutcome>,
}

/// Where the model pointed on one sample, at S x S.
#[derive(Clone, Debug)]
pub struct SampleOutcome {
    /// Index into the evaluated samples.
    pub index: usize,
    /// The highest-probability pixel, `y * S + x`.
    pub argmax: usize,
    /// The maximum lies in the ground-truth region (the pointing game's hit).
    pub hit: bool,
    /// Pixels scoring above the best ground-truth pixel: 0 on a hit, large when the
    /// model looked elsewhere (the worst-first order).
    pub gt_rank: u64,
    /// The ground truth at S x S, one bit a pixel.
    pub gt_bits: Vec<u64>,
}

impl SampleOutcome {
    fn of(index: usize, prob: &[f32], gt: &[u8]) -> SampleOutcome {
        let mut argmax = 0;
        let mut best = f32::NEG_INFINITY;
        let mut best_gt = f32::NEG_INFINITY;
        let mut gt_bits = vec![0u64; gt.len().div_ceil(64)];
        for (i, (&p, &g)) in prob.iter().zip(gt).enumerate() {
            if p > best {
                best = p;
                argmax = i;
            }
            if g > 0 {
                gt_bits[i / 64] |= 1 << (i % 64);
                best_gt = best_gt.max(p);
            }
        }
        let gt_rank = prob.iter().filter(|&&p| p > best_gt).count() as u64;
        SampleOutcome {
            index,
            argmax,
            hit: gt.get(argmax).is_some_and(|&g| g > 0),
            gt_rank,
            gt_bits,
        }
    }

    /// Whether pixel `i` (at S x S) is in the ground truth.
    pub fn in_gt(&self, i: usize) -> bool {
        self.gt_bits
            .get(i / 64)
            .is_some_and(|w| w >> (i % 64) & 1 == 1)
    }
}

impl EvalResult {
    pub fn samples_per_second(&self) -> f64 {
        self.samples as f64 / self.seconds.max(1e-9)
    }
}

/// What the forward function of [`evaluate_with`] returns for a batch: probabilities
/// [B,1,S,S] (any device) and, if it has logits, the summed loss over the batch.
pub struct BatchOutput {
    pub probabilities: Tensor,
    pub loss_sum: Option<f64>,
}

/// Evaluates `samples` in order with `forward`; `on_progress(done, total)` after each
/// batch.
pub fn evaluate_with(
    samples: &[DataSample],
    prep: &Preprocessing,
    vocab: &Vocabulary,
    opts: &EvalOptions,
    forward: &mut dyn FnMut(&Batch, &[EncodedCommand]) -> anyhow::Result<BatchOutput>,
    on_progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<EvalResult> {
    evaluate_batches(samples, prep, vocab, opts, None, forward, on_progress)
}

/// [`evaluate_with`], the loader leaving out the images `skip` names.
fn evaluate_batches(
    samples: &[DataSample],
    prep: &Preprocessing,
    vocab: &Vocabulary,
    opts: &EvalOptions,
    skip: Option<SkipImage>,
    forward: &mut dyn FnMut(&Batch, &[EncodedCommand]) -> anyhow::Result<BatchOutput>,
    on_progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<EvalResult> {
    let t0 = Instant::now();
    anyhow::ensure!(!samples.is_empty(), "no samples to evaluate");
    let s = prep.image_size as usize;
    let plan: Vec<Vec<PlanItem>> = (0..samples.len())
        .map(|index| PlanItem {
            index,
            grayscale: false,
        })
        .collect::<Vec<_>>()
        .chunks(opts.batch.max(1))
        .map(<[_]>::to_vec)
        .collect();
    let loader = Loader::spawn(
        Arc::new(samples.to_vec()),
        plan,
        0,
        prep.clone(),
        opts.prefetch,
        skip,
    );
    let mut evaluator = Evaluator::new(&DEFAULT_KS, opts.threshold);
    let mut loss_sum = 0.0;
    let mut has_loss = true;
    let mut done = 0;
    let mut outcomes = Vec::with_capacity(samples.len());
    while let Some(batch) = loader.next_batch() {
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Err(Cancelled.into());
        }
        let batch = batch?;
        let cmds: Vec<EncodedCommand> = batch
            .items
            .iter()
            .map(|i| preprocess::encode_command(&samples[i.index].command, vocab, prep))
            .collect();
        let out = forward(&batch, &cmds)?;
        let b = batch.items.len() as i64;
        anyhow::ensure!(
            out.probabilities.size() == [b, 1, s as i64, s as i64],
            "the model returned {:?}, expected [{b}, 1, {s}, {s}]",
            out.probabilities.size()
        );
        match out.loss_sum {
            Some(l) => loss_sum += l,
            None => has_loss = false,
        }
        let probs = Vec::<f32>::try_from(
            out.probabilities
                .to_device(Device::Cpu)
                .to_kind(Kind::Float)
                .flatten(0, -1),
        )?;
        let inputs: Vec<SampleInput<'_>> = batch
            .items
            .iter()
            .enumerate()
            .map(|(j, it)| {
                let d = &samples[it.index];
                SampleInput {
                    prob: &probs[j * s * s..(j + 1) * s * s],
                    gt: &batch.masks[j],
                    width: s,
                    height: s,
                    category: d.category,
                    command: &d.command,
                }
            })
            .collect();
        evaluator.add_batch(&inputs)?;
        for (j, it) in batch.items.iter().enumerate() {
            outcomes.push(SampleOutcome::of(
                it.index,
                &probs[j * s * s..(j + 1) * s * s],
                &batch.masks[j],
            ));
        }
        done += batch.items.len();
        on_progress(done, samples.len());
    }
    Ok(EvalResult {
        report: evaluator.finish(),
        loss: if has_loss {
            loss_sum / done.max(1) as f64
        } else {
            f64::NAN
        },
        samples: done,
        seconds: t0.elapsed().as_secs_f64(),
        outcomes,
    })
}

/// Evaluates a native model (eval mode, no gradient), with its validation loss.
pub fn evaluate_model(
    model: &Model,
    samples: &[DataSample],
    opts: &EvalOptions,
    on_progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<EvalResult> {
    let net = &model.net;
    let device = net.device();
    let prep = net.config().preprocessing.clone();
    let s = prep.image_size;
    let dim = model.vocab.dim();
    let mut forward = |batch: &Batch, cmds: &[EncodedCommand]| -> anyhow::Result<BatchOutput> {
        let wb = preprocess::word_batch(cmds, dim, device);
        let words = super::net::words_for(net, &wb)?;
        let images = batch.image_tensor()?.to_kind(Kind::Float).to_device(device);
        let target = batch.mask_tensor(s).to_device(device);
        tch::no_grad(|| {
            let logits = net.forward_t(&images, words, &wb.mask, false);
            let loss = bce_with_logits_loss(&logits, &target).double_value(&[]);
            Ok(BatchOutput {
                probabilities: logits.sigmoid(),
                loss_sum: Some(loss * batch.items.len() as f64),
            })
        })
    };
    evaluate_with(
        samples,
        &prep,
        &model.vocab,
        opts,
        &mut forward,
        on_progress,
    )
}

/// [`evaluate_model`] with the backbone's features from `store` (computed one image at a
/// time, kept while it has room): what training validates with, so a run's validation
/// does not depend on the cache's size.
pub fn evaluate_model_with_features(
    model: &Model,
    samples: &[DataSample],
    opts: &EvalOptions,
    store: &mut FeatureStore,
    on_progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<EvalResult> {
    let net = &model.net;
    let device = net.device();
    let prep = net.config().preprocessing.clone();
    let s = prep.image_size;
    let dim = model.vocab.dim();
    let skip = store.skip_decoding();
    let mut forward = |batch: &Batch, cmds: &[EncodedCommand]| -> anyhow::Result<BatchOutput> {
        let wb = preprocess::word_batch(cmds, dim, device);
        let words = super::net::words_for(net, &wb)?;
        let target = batch.mask_tensor(s).to_device(device);
        tch::no_grad(|| {
            let features = store.batch_features(net, batch)?;
            let logits = net.forward_from_features_t(&features, words, &wb.mask, false);
            let loss = bce_with_logits_loss(&logits, &target).double_value(&[]);
            Ok(BatchOutput {
                probabilities: logits.sigmoid(),
                loss_sum: Some(loss * batch.items.len() as f64),
            })
        })
    };
    evaluate_batches(
        samples,
        &prep,
        &model.vocab,
        opts,
        skip,
        &mut forward,
        on_progress,
    )
}

/// Evaluates any segmenter (a TorchScript module, say): no loss.
pub fn evaluate_segmenter(
    seg: &dyn Segmenter,
    samples: &[DataSample],
    opts: &EvalOptions,
    on_progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<EvalResult> {
    let prep = seg.preprocessing().clone();
    let mut forward = |batch: &Batch, cmds: &[EncodedCommand]| -> anyhow::Result<BatchOutput> {
        Ok(BatchOutput {
            probabilities: seg.probabilities(&batch.image_tensor()?.to_kind(Kind::Float), cmds)?,
            loss_sum: None,
        })
    };
    evaluate_with(
        samples,
        &prep,
        seg.vocabulary(),
        opts,
        &mut forward,
        on_progress,
    )
}

/// One entry of the worst-first list.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Worst {
    pub token: String,
    pub command: String,
    /// Pixels the model scored above the best ground-truth pixel.
    pub gt_rank: u64,
}

/// The evaluated samples the model did worst on first (the pointing game's misses, by how
/// far the best ground-truth pixel ranks), at most 50.
pub fn worst_first(r: &EvalResult, samples: &[DataSample]) -> Vec<Worst> {
    let mut o: Vec<_> = r.outcomes.iter().filter(|o| !o.hit).collect();
    o.sort_by_key(|o| std::cmp::Reverse(o.gt_rank));
    o.into_iter()
        .take(50)
        .map(|o| Worst {
            token: samples[o.index].token.clone(),
            command: samples[o.index].command.clone(),
            gt_rank: o.gt_rank,
        })
        .collect()
}
