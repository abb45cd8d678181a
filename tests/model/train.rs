//! Training and evaluation on tiny synthetic data (`regseg synth`), with a tiny config of
//! the real network (C = 16, 64 x 64 input) so that every run takes a second or two:
//! resume equals an uninterrupted run bit for bit (one CPU thread), the cancel flag
//! mid-epoch writes a checkpoint that resumes, the learning rates the trainer applies are
//! the schedule's, eval reports equal the Evaluator's on the same predictions (and an
//! oracle scores 100), `regseg train` / `regseg eval` on a project's accepted samples, and
//! a real SIGINT to `regseg train` leaving a checkpoint that resumes.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};

use regseg_core::metrics::{DEFAULT_KS, Evaluator};
use regseg_core::sample::Split;
use regseg_model::eval::{self, BatchOutput, EvalOptions};
use regseg_model::layers::InitMode;
use regseg_model::model_file::{Model, Provenance};
use regseg_model::net::Net;
use regseg_model::predict::Segmenter;
use regseg_model::train::data::{DataSample, DataSource, Dataset};
use regseg_model::train::{
    self, ScheduleKind, Start, TrainData, TrainEvent, TrainOptions, TrainOutcome,
};
use regseg_model::train::{features, seeds};
use regseg_synth as synth;
use regseg_synth::SynthConfig;
use regseg_text::config::{Embedding, ModelConfig};
use regseg_text::train_schedule::PolyDecayConfig;
use regseg_text::vocab::{Vocabulary, tokenize};
use safetensors::SafeTensors;
use tch::Device;

/// Training runs share libtorch's global generator and thread count: one at a time.
static LOCK: Mutex<()> = Mutex::new(());

fn lock() -> MutexGuard<'static, ()> {
    let g = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    g
}

use crate::common::{ok, regseg};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A synthetic train folder and val folder (160 x 90 images) under `root`.
fn synth_data(root: &Path) -> (PathBuf, PathBuf) {
    let tr = root.join("synth-train");
    let va = root.join("synth-val");
    for (dir, split, seed, scenes) in [
        (&tr, synth::Split::Train, 11, 3),
        (&va, synth::Split::Val, 12, 1),
    ] {
        let c = SynthConfig {
            scenes,
            seed,
            width: 160,
            height: 90,
            split,
            overlays: false,
            roughness: None,
        };
        synth::generate(&c, dir).unwrap();
    }
    (tr, va)
}

/// The real network, shrunk: ResNet-18, C = 16, 64 x 64 input, a learned embedding over
/// the training words.
fn tiny_model(train: &[DataSample], seed: i64) -> Model {
    let mut c = ModelConfig::demo();
    c.preset = "tiny".into();
    c.channels = 16;
    c.heads = 4;
    c.ff_dim = 32;
    c.aspp_channels = 16;
    c.head_widths = [16, 8, 8];
    c.preprocessing.image_size = 64;
    c.preprocessing.max_words = 12;
    let p = &c.preprocessing;
    let words: Vec<String> = train
        .iter()
        .flat_map(|d| tokenize(&d.command, p.tokenizer, p.lowercase))
        .collect();
    let vocab = Vocabulary::learned(words, c.word_dim as usize);
    c.embedding = Embedding::Learned {
        vocab_size: vocab.len() as i64,
    };
    tch::manual_seed(seed);
    let net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
    Model::new(net, vocab, Provenance::now("test", vec![])).unwrap()
}

fn options(schedule: ScheduleKind, epochs: u64) -> TrainOptions {
    TrainOptions {
        epochs,
        batch: 2,
        lr: 1e-3,
        weight_decay: 5e-3,
        schedule,
        grayscale: 0.5,
        seed: 5,
        early_stop: None,
        threshold: 0.5,
        keep: 0,
        prefetch: 2,
        feature_cache_mib: 64,
    }
}

struct Fixture {
    _dir: tempfile::TempDir,
    root: PathBuf,
    source: DataSource,
    train: Vec<DataSample>,
    val: Vec<DataSample>,
}

fn fixture(n_train: usize) -> Fixture {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    let (tr, va) = synth_data(&root);
    let source = DataSource::Rnr { dirs: vec![tr, va] };
    let data = Dataset::load(&source).unwrap();
    let train = data.split(Split::Train, Some(n_train));
    let val = data.split(Split::Val, Some(2));
    assert_eq!(train.len(), n_train, "synthetic training samples");
    assert_eq!(val.len(), 2, "synthetic validation samples");
    Fixture {
        _dir: dir,
        root,
        source,
        train,
        val,
    }
}

impl Fixture {
    fn data(&self) -> TrainData<'_> {
        TrainData {
            source: &self.source,
            max_samples: None,
            train: self.train.clone(),
            val: self.val.clone(),
        }
    }

    /// Trains into `run`; `stop_at(event)` says when to raise the cancel flag. Returns the
    /// outcome and the (epoch, batch, lr) of every batch trained.
    fn run(
        &self,
        run: &str,
        start: Start,
        opts: &TrainOptions,
        stop_at: &dyn Fn(&TrainEvent<'_>) -> bool,
    ) -> (TrainOutcome, Vec<(u64, usize, f64)>) {
        if matches!(start, Start::Resume) {
            // A resumed run is a new process: libtorch's generator is not where the
            // interrupted run left it.
            tch::manual_seed(0x5eed);
        }
        let cancel = AtomicBool::new(false);
        let mut lrs = Vec::new();
        let mut on = |e: &TrainEvent<'_>| {
            if let TrainEvent::Batch {
                epoch, batch, lr, ..
            } = e
            {
                lrs.push((*epoch, *batch, *lr));
            }
            if stop_at(e) {
                cancel.store(true, Ordering::SeqCst);
            }
        };
        let out = train::train(
            &self.root.join(run),
            start,
            &self.data(),
            opts,
            &cancel,
            &mut on,
        )
        .unwrap();
        (out, lrs)
    }
}

/// Every tensor of a safetensors file, as raw bytes.
fn tensors(path: &Path) -> BTreeMap<String, Vec<u8>> {
    let bytes = std::fs::read(path).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    st.tensors()
        .into_iter()
        .map(|(n, v)| (n, v.data().to_vec()))
        .collect()
}

fn assert_same_tensors(a: &Path, b: &Path) {
    let (ta, tb) = (tensors(a), tensors(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{} vs {}",
        a.display(),
        b.display()
    );
    for (name, bytes) in &ta {
        assert!(
            bytes == &tb[name],
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn never(_: &TrainEvent<'_>) -> bool {
    false
}

/// Poly schedule, 6 samples in 3 batches an epoch, 2 epochs: straight; cancelled at the
/// epoch boundary and resumed; cancelled mid-epoch (after batch 2 of epoch 1) and resumed.
/// Weights, AdamW moments, BatchNorm statistics, best.model and the history agree bit for
/// bit, and the rates applied are the polynomial decay's.
#[test]
fn resume_and_cancel_equal_an_uninterrupted_run() {
    let _g = lock();
    let f = fixture(6);
    let opts = options(ScheduleKind::Poly, 2);
    let init = || Start::Fresh(Box::new(tiny_model(&f.train, 3)));

    let (straight, lrs) = f.run("straight", init(), &opts, &never);
    assert!(!straight.interrupted && straight.epochs == 2);
    // The learning rates applied: the schedule's, batch by batch.
    let poly = PolyDecayConfig {
        initial_lr: opts.lr,
        total_steps: 6,
        power: 0.5,
        min_lr: 0.0,
        unit: regseg_text::train_schedule::StepUnit::Batch,
    };
    assert_eq!(lrs.len(), 6);
    for (step, (_, _, lr)) in lrs.iter().enumerate() {
        assert_eq!(
            lr.to_bits(),
            poly.lr_at(step as u64).to_bits(),
            "step {step}"
        );
    }
    let history = train::history(&f.root.join("straight")).unwrap();
    assert_eq!(history.len(), 2);
    assert_eq!(history[0].lr.to_bits(), poly.lr_at(0).to_bits());
    assert_eq!(history[1].lr.to_bits(), poly.lr_at(3).to_bits());
    assert!(
        history
            .iter()
            .all(|h| h.val_pgm.is_some() && h.val_loss.is_some())
    );
    assert!(history[0].best, "the first epoch is the best so far");

    // Stopped after epoch 1 (the flag raised during the epoch's report), then resumed.
    let (first, _) = f.run(
        "boundary",
        init(),
        &opts,
        &|e| matches!(e, TrainEvent::Epoch(r) if r.epoch == 1),
    );
    assert!(first.interrupted && first.epochs == 1);
    let run = f.root.join("boundary");
    assert!(run.join("checkpoint-epoch-001.safetensors").is_file());
    assert!(!run.join("checkpoint-epoch-002.safetensors").exists());
    let (second, lrs2) = f.run("boundary", Start::Resume, &opts, &never);
    assert!(!second.interrupted && second.epochs == 2);
    assert_eq!(lrs2, lrs[3..].to_vec());

    // Cancelled mid-epoch: after batch 2 of 3 of epoch 1.
    let (mid, lrs3) = f.run("mid", init(), &opts, &|e| {
        matches!(
            e,
            TrainEvent::Batch {
                epoch: 1,
                batch: 2,
                ..
            }
        )
    });
    assert!(mid.interrupted && mid.epochs == 0);
    let run_mid = f.root.join("mid");
    assert!(run_mid.join(train::LAST_CHECKPOINT).is_file());
    assert!(!run_mid.join("checkpoint-epoch-001.safetensors").exists());
    assert_eq!(lrs3.len(), 2);
    let (rest, lrs4) = f.run("mid", Start::Resume, &opts, &never);
    assert!(!rest.interrupted && rest.epochs == 2);
    assert_eq!([lrs3, lrs4].concat(), lrs);

    for other in ["boundary", "mid"] {
        let o = f.root.join(other);
        let st = f.root.join("straight");
        assert_same_tensors(
            &st.join(train::LAST_CHECKPOINT),
            &o.join(train::LAST_CHECKPOINT),
        );
        assert_same_tensors(
            &st.join("checkpoint-epoch-001.safetensors"),
            &o.join("checkpoint-epoch-001.safetensors"),
        );
        assert_same_tensors(&st.join(train::BEST_MODEL), &o.join(train::BEST_MODEL));
        let h = train::history(&o).unwrap();
        assert_eq!(h.len(), 2);
        for (a, b) in history.iter().zip(&h) {
            assert_eq!(a.train_loss.to_bits(), b.train_loss.to_bits(), "{other}");
            assert_eq!(a.val_loss, b.val_loss, "{other}");
            assert_eq!(a.val_pgm, b.val_pgm, "{other}");
            assert_eq!((a.lr, a.next_lr, a.best), (b.lr, b.next_lr, b.best));
        }
    }
    // The checkpoint holds no frozen backbone tensor, but every trainable one with its
    // AdamW moments, and the BatchNorm statistics of trainable layers.
    let t = tensors(&f.root.join("straight").join(train::LAST_CHECKPOINT));
    assert!(
        !t.keys()
            .any(|n| n.starts_with("layer1.") || n.starts_with("conv1."))
    );
    assert!(t.contains_key("conv_fuse.1.running_mean"));
    assert!(t.contains_key("adamw.m.conv_fuse.0.weight"));
    assert!(t.contains_key("adamw.v.text_encoder.embedding.weight"));
    // Training changed the trainable weights and left the backbone alone.
    let init_model = Model::load(
        &f.root.join("straight").join(train::INIT_MODEL),
        Device::Cpu,
    )
    .unwrap();
    let best = Model::load(
        &f.root.join("straight").join(train::BEST_MODEL),
        Device::Cpu,
    )
    .unwrap();
    let (vi, vb) = (
        init_model.net.var_store().variables(),
        best.net.var_store().variables(),
    );
    assert!(vi["layer4.1.conv2.weight"].equal(&vb["layer4.1.conv2.weight"]));
    assert!(!vi["conv_fuse.0.weight"].equal(&vb["conv_fuse.0.weight"]));
    assert_eq!(best.provenance.source, "train");
}

/// Plateau schedule: one epoch, then `--resume` with more epochs continues the same run
/// as a two-epoch run (the plateau schedule does not depend on the epoch count); a fresh
/// start into a run folder is refused, and so is resuming on other data.
/// The feature cache changes the work, not the maths: the same weights and history, bit
/// for bit, with the cache and without it, and fewer backbone passes with it (the
/// synthetic scenes share an image between commands, and epoch 2 finds every image).
#[test]
fn the_feature_cache_changes_no_weight() {
    let _g = lock();
    let f = fixture(6);
    let init = || Start::Fresh(Box::new(tiny_model(&f.train, 6)));
    let passes = |run: &str, mib: usize| {
        let opts = TrainOptions {
            feature_cache_mib: mib,
            ..options(ScheduleKind::Plateau, 2)
        };
        let cancel = AtomicBool::new(false);
        let mut last = (0, 0);
        train::train(
            &f.root.join(run),
            init(),
            &f.data(),
            &opts,
            &cancel,
            &mut |e| {
                if let TrainEvent::Features { hits, misses, .. } = e {
                    last = (*hits, *misses);
                }
            },
        )
        .unwrap();
        last
    };
    let (cold_hits, cold_misses) = passes("uncached", 0);
    let (hits, misses) = passes("cached", 64);
    // 2 epochs of 6 training and 2 validation samples.
    assert_eq!((cold_hits, cold_misses), (0, 16));
    assert_eq!(hits + misses, 16);
    // With the cache the backbone sees each distinct (image, grayscale) once.
    let opts = options(ScheduleKind::Plateau, 2);
    let train_ids = features::content_ids(&f.train).unwrap();
    let val_ids = features::content_ids(&f.val).unwrap();
    let mut keys = std::collections::HashSet::new();
    for epoch in 1..=2 {
        for batch in seeds::epoch_plan(opts.seed, epoch, 6, opts.batch, opts.grayscale) {
            for it in batch {
                keys.insert((0, train_ids[it.index], it.grayscale));
            }
        }
    }
    for id in val_ids {
        keys.insert((1, id, false));
    }
    assert_eq!(misses as usize, keys.len(), "{hits} hits, {misses} misses");
    assert!(misses < 16, "the fixture's scenes share images");
    assert_same_tensors(
        &f.root.join("uncached").join(train::LAST_CHECKPOINT),
        &f.root.join("cached").join(train::LAST_CHECKPOINT),
    );
    assert_same_tensors(
        &f.root.join("uncached").join(train::BEST_MODEL),
        &f.root.join("cached").join(train::BEST_MODEL),
    );
    // The same history but for the clock.
    let maths = |run: &str| {
        train::history(&f.root.join(run))
            .unwrap()
            .into_iter()
            .map(|r| {
                (
                    r.train_loss.to_bits(),
                    r.val_loss.map(f64::to_bits),
                    r.val_pgm.map(f64::to_bits),
                    r.val_iou.map(f64::to_bits),
                    r.best,
                )
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(maths("uncached"), maths("cached"));
}

#[test]
fn plateau_run_extended_by_resume_equals_a_longer_run() {
    let _g = lock();
    let f = fixture(4);
    let init = || Start::Fresh(Box::new(tiny_model(&f.train, 4)));
    let (two, lrs) = f.run("two", init(), &options(ScheduleKind::Plateau, 2), &never);
    assert_eq!(two.epochs, 2);
    assert!(lrs.iter().all(|l| l.2 == 1e-3));
    let (one, _) = f.run("one", init(), &options(ScheduleKind::Plateau, 1), &never);
    assert_eq!(one.epochs, 1);
    let (more, _) = f.run(
        "one",
        Start::Resume,
        &options(ScheduleKind::Plateau, 2),
        &never,
    );
    assert_eq!(more.epochs, 2);
    assert_same_tensors(
        &f.root.join("two").join(train::LAST_CHECKPOINT),
        &f.root.join("one").join(train::LAST_CHECKPOINT),
    );
    let cancel = AtomicBool::new(false);
    let err = train::train(
        &f.root.join("one"),
        init(),
        &f.data(),
        &options(ScheduleKind::Plateau, 2),
        &cancel,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("already holds a training run"),
        "{err}"
    );
    let mut other = f.data();
    other.train.pop();
    let err = train::train(
        &f.root.join("one"),
        Start::Resume,
        &other,
        &options(ScheduleKind::Plateau, 3),
        &cancel,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(err.to_string().contains("data differs"), "{err}");
}

/// The eval path on a real (untrained) model and real data: the report equals an
/// Evaluator fed the same predictions and ground truth; counts, monotone Recall@k,
/// Recall@1 = PGM; an oracle (the ground truth as probabilities) scores 100 everywhere;
/// `regseg eval` writes the same numbers as JSON and Markdown.
#[test]
fn eval_reports_equal_the_evaluator_and_an_oracle_scores_100() {
    let _g = lock();
    let f = fixture(4);
    let model = tiny_model(&f.train, 7);
    let samples: Vec<DataSample> = [f.val.clone(), f.train.clone()].concat();
    let opts = EvalOptions {
        batch: 4,
        threshold: 0.5,
        prefetch: 2,
        cancel: None,
    };
    let prep = model.net.config().preprocessing.clone();
    let side = prep.image_size as usize;

    let direct = eval::evaluate_model(&model, &samples, &opts, &mut |_, _| {}).unwrap();
    // The same predictions through our own Evaluator, with the ground truth loaded apart.
    let mut evaluator = Evaluator::new(&DEFAULT_KS, 0.5);
    let mut seen = 0;
    let mut forward = |batch: &regseg_model::train::data::Batch,
                       cmds: &[regseg_model::preprocess::EncodedCommand]|
     -> anyhow::Result<BatchOutput> {
        let p = model.probabilities(&batch.image_tensor()?, cmds)?;
        let flat = Vec::<f32>::try_from(p.flatten(0, -1)).unwrap();
        for (j, it) in batch.items.iter().enumerate() {
            let d = &samples[it.index];
            let gt = regseg_model::train::data::load_sample(d, &prep, false)
                .unwrap()
                .mask;
            evaluator
                .add(
                    &flat[j * side * side..(j + 1) * side * side],
                    &gt,
                    side,
                    side,
                    d.category,
                    &d.command,
                )
                .unwrap();
            seen += 1;
        }
        Ok(BatchOutput {
            probabilities: p,
            loss_sum: None,
        })
    };
    let wrapped = eval::evaluate_with(
        &samples,
        &prep,
        &model.vocab,
        &opts,
        &mut forward,
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(seen, samples.len());
    let mine = evaluator.finish();
    assert_eq!(wrapped.report, mine);
    assert_eq!(direct.report, mine);
    assert!(direct.loss.is_finite() && wrapped.loss.is_nan());
    let r = &direct.report;
    assert_eq!(r.samples as usize, samples.len());
    assert_eq!(r.overall.pgm, r.overall.recall_at(1));
    let recalls: Vec<f64> = r
        .overall
        .recall
        .iter()
        .map(|x| x.percent.unwrap())
        .collect();
    assert!(recalls.windows(2).all(|w| w[0] <= w[1]), "{recalls:?}");
    let by_cat: u64 = r.by_category.iter().map(|c| c.scores.samples).sum();
    let by_len: u64 = r.by_length.iter().map(|c| c.scores.samples).sum();
    assert_eq!((by_cat, by_len), (r.samples, r.samples));

    // The oracle.
    let mut oracle = |batch: &regseg_model::train::data::Batch,
                      _: &[regseg_model::preprocess::EncodedCommand]|
     -> anyhow::Result<BatchOutput> {
        Ok(BatchOutput {
            probabilities: batch.mask_tensor(side as i64),
            loss_sum: None,
        })
    };
    let o = eval::evaluate_with(
        &samples,
        &prep,
        &model.vocab,
        &opts,
        &mut oracle,
        &mut |_, _| {},
    )
    .unwrap()
    .report;
    assert_eq!(o.overall.empty_gt, 0);
    assert_eq!(o.overall.pgm, Some(100.0));
    assert!(o.overall.recall.iter().all(|x| x.percent == Some(100.0)));
    assert_eq!(o.overall.iou[0].percent, Some(100.0));
    assert_eq!(o.overall.centre_pgm, r.overall.centre_pgm);

    // The CLI on the validation folder writes the same report.
    let model_path = f.root.join("tiny.model");
    model.save(&model_path).unwrap();
    let out_dir = f.root.join("eval-out");
    let DataSource::Rnr { dirs } = &f.source else {
        unreachable!()
    };
    let va = &dirs[1];
    let stdout = ok(&regseg(&[
        "eval",
        "--model",
        s(&model_path),
        "--rnr",
        s(va),
        "--split",
        "val",
        "--batch",
        "4",
        "--max-samples",
        "2",
        "--threads",
        "1",
        "--out",
        s(&out_dir),
        "--json",
    ]));
    let printed: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("eval.json")).unwrap()).unwrap();
    assert_eq!(printed, written);
    let val_report = eval::evaluate_model(&model, &f.val, &opts, &mut |_, _| {})
        .unwrap()
        .report;
    let want = serde_json::to_value(&val_report).unwrap();
    for key in ["samples", "overall", "by_category", "by_length"] {
        assert_eq!(written[key], want[key], "{key}");
    }
    assert_eq!(written["split"], "val");
    assert!(
        written["paper"]["methods"].is_array(),
        "paper numbers for val"
    );
    let md = std::fs::read_to_string(out_dir.join("eval.md")).unwrap();
    assert!(md.contains("| method | PGM | Recall@5"), "{md}");
    assert!(md.contains("Paper TBM (val)") && md.contains("by action category"));

    // --plan: the planner over each predicted map and each ground truth, beside PGM.
    let plan_out = f.root.join("eval-plan");
    let stdout = ok(&regseg(&[
        "eval",
        "--model",
        s(&model_path),
        "--rnr",
        s(va),
        "--split",
        "val",
        "--max-samples",
        "2",
        "--threads",
        "1",
        "--plan",
        "--out",
        s(&plan_out),
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let plan = &v["plan"];
    assert_eq!(plan["samples"], 2, "{plan}");
    let share = |k: &str| plan[k].as_f64().unwrap();
    for k in ["goal_in_region", "solved", "success", "ground_truth_solved"] {
        assert!((0.0..=1.0).contains(&share(k)), "{k}: {plan}");
    }
    assert!(share("success") <= share("solved").min(share("goal_in_region")));
    // The synthetic scenes' ground-truth regions are on open road: the planner reaches them.
    assert_eq!(share("ground_truth_solved"), 1.0, "{plan}");
    let per: &Vec<serde_json::Value> = plan["per_sample"].as_array().unwrap();
    for p in per {
        let ok = p["status"] == "solved" && p["goal_in_region"] == true;
        assert_eq!(p["success"], ok, "{p}");
    }
    let md = std::fs::read_to_string(plan_out.join("eval.md")).unwrap();
    assert!(
        md.contains("### Planning to the model's regions (2 samples"),
        "{md}"
    );
}

/// One RNR folder holding both synthetic splits (what `regseg import talk2car` reads).
fn merged_rnr(tr: &Path, va: &Path, out: &Path) {
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(p.join("talk2car_w_rpn_no_duplicates.json")).unwrap(),
        )
        .unwrap()
    };
    let (a, b) = (read(tr), read(va));
    let merged = serde_json::json!({ "train": a["train"], "val": b["val"] });
    std::fs::create_dir_all(out.join("imgs")).unwrap();
    std::fs::create_dir_all(out.join("masks")).unwrap();
    std::fs::write(
        out.join("talk2car_w_rpn_no_duplicates.json"),
        serde_json::to_vec(&merged).unwrap(),
    )
    .unwrap();
    for dir in [tr, va] {
        for sub in ["imgs", "masks"] {
            for e in std::fs::read_dir(dir.join(sub)).unwrap() {
                let e = e.unwrap();
                std::fs::copy(e.path(), out.join(sub).join(e.file_name())).unwrap();
            }
        }
    }
}

/// `regseg import talk2car --masks accepted`, then `regseg train --project` on its
/// accepted samples for one epoch, `regseg eval --project` of the best model, and
/// `predict` with it.
/// A project imported from synthetic scenes with `--masks accepted`, and a tiny model
/// file for it; returns (project, model file, its dataset).
fn project_with_tiny_model(root: &Path) -> (PathBuf, PathBuf, Dataset) {
    let (tr, va) = synth_data(root);
    let rnr = root.join("rnr");
    merged_rnr(&tr, &va, &rnr);
    let project = root.join("project");
    ok(&regseg(&[
        "import",
        "talk2car",
        "--commands",
        s(&rnr.join("talk2car_w_rpn_no_duplicates.json")),
        "--images",
        s(&rnr.join("imgs")),
        "--out",
        s(&project),
        "--masks",
        "accepted",
        "--user",
        "max",
    ]));
    let data = Dataset::from_project(&project).unwrap();
    let train = data.split(Split::Train, Some(4));
    assert_eq!(train.len(), 4);
    assert!(!data.split(Split::Val, None).is_empty());
    let init = root.join("tiny.model");
    tiny_model(&train, 9).save(&init).unwrap();
    (project, init, data)
}

/// `regseg train` from `init` on the project's samples: 4 of them, batches of 2, one
/// thread.
fn train_args(project: &Path, run: &Path, init: &Path, epochs: &str) -> Vec<String> {
    [
        "train",
        "--project",
        s(project),
        "--out",
        s(run),
        "--init",
        s(init),
        "--epochs",
        epochs,
        "--batch",
        "2",
        "--max-samples",
        "4",
        "--threads",
        "1",
    ]
    .map(str::to_string)
    .to_vec()
}

#[test]
fn train_and_eval_on_a_projects_accepted_samples() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let (project, init, data) = project_with_tiny_model(root);
    let train = data.split(Split::Train, Some(4));
    let run = root.join("run");
    let mut args = train_args(&project, &run, &init, "1");
    args.push("--json".into());
    let out = ok(&regseg(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
    ));
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["outcome"]["epochs"], 1);
    assert_eq!(j["outcome"]["interrupted"], false);
    assert_eq!(j["history"].as_array().unwrap().len(), 1);
    assert_eq!(j["history"][0]["train_samples"], 4);
    assert!(j["history"][0]["val_pgm"].is_number());
    for f in [
        "run.json",
        "init.model",
        "best.model",
        "history.jsonl",
        "last.safetensors",
        "checkpoint-epoch-001.safetensors",
    ] {
        assert!(run.join(f).is_file(), "{f}");
    }
    // Resuming a finished run with more epochs goes on; other settings are refused.
    let err = regseg(&["train", "--out", s(&run), "--resume", "--lr", "0.1"]);
    assert!(!err.status.success());
    assert!(String::from_utf8_lossy(&err.stderr).contains("--lr cannot change on --resume"));

    let best = run.join("best.model");
    let eval_out = root.join("eval");
    let md = ok(&regseg(&[
        "eval",
        "--model",
        s(&best),
        "--project",
        s(&project),
        "--split",
        "val",
        "--out",
        s(&eval_out),
        "--threads",
        "1",
    ]));
    assert!(md.contains("### PGM, Recall@k and overall IoU"), "{md}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(eval_out.join("eval.json")).unwrap())
            .unwrap();
    assert_eq!(
        report["samples"].as_u64().unwrap() as usize,
        data.split(Split::Val, None).len()
    );
    let img = &train[0].image;
    let p = ok(&regseg(&[
        "predict",
        "--model",
        s(&best),
        "--image",
        s(img),
        "--command",
        &train[0].command,
        "--json",
    ]));
    assert!(p.contains("max_probability"));
}

/// Ctrl+C during `regseg train`: the run stops after the batch in progress, writes a
/// checkpoint, exits with status 130, and `--resume` goes on from there.
#[cfg(unix)]
#[test]
fn ctrl_c_writes_a_checkpoint_that_resumes() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let (project, init, _) = project_with_tiny_model(root);
    let run = root.join("run");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args(train_args(&project, &run, &init, "100000"))
        .env("REGSEG_DEVICE", "cpu")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupt once the run is under way (its first epoch checkpoint is written).
    let first = run.join(train::checkpoint_name(1));
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !first.exists() {
        assert!(
            std::time::Instant::now() < deadline,
            "no epoch finished in 120 s"
        );
        assert!(child.try_wait().unwrap().is_none(), "train ended early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let last = run.join(train::LAST_CHECKPOINT);
    assert!(last.is_file(), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("checkpoint {}", last.display())) && stdout.contains("--resume"),
        "{stdout}"
    );
    let done = train::history(&run).unwrap().len();
    assert!((1..100000).contains(&done), "{done}");

    // --resume continues from the checkpoint to one more epoch than was finished.
    let more = (done + 1).to_string();
    ok(&regseg(&[
        "train",
        "--out",
        s(&run),
        "--resume",
        "--epochs",
        &more,
        "--threads",
        "1",
    ]));
    assert_eq!(train::history(&run).unwrap().len(), done + 1);
}

/// `regseg train --project P --from MODEL --val-share`: fine-tuning on the accepted
/// samples of the chosen splits with a share held out to validate; the best model names
/// its parent, the project's state it learned from and the samples used.
#[test]
fn fine_tuning_holds_out_a_share_and_records_its_parent_state_and_samples() {
    use sha2::Digest;
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let (project, init, data) = project_with_tiny_model(root);
    let run = root.join("run");
    let args = |share: &str| {
        vec![
            "train",
            "--project",
            s(&project),
            "--out",
            s(&run),
            "--from",
            s(&init),
            "--val-share",
            share,
            "--splits",
            "train,val",
            "--epochs",
            "1",
            "--batch",
            "2",
            "--threads",
            "1",
            "--json",
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>()
    };
    let a = args("0.5");
    let j: serde_json::Value = serde_json::from_str(&ok(&regseg(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
    )))
    .unwrap();
    let pool: BTreeSet<&str> = data
        .samples
        .iter()
        .filter(|x| matches!(x.split, Split::Train | Split::Val))
        .map(|x| x.token.as_str())
        .collect();
    let best = Model::load(&run.join("best.model"), Device::Cpu).unwrap();
    let t = best.provenance.training.as_ref().unwrap();
    let side = |k: &str| -> BTreeSet<String> {
        t[k].as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    let (train, val) = (side("train_tokens"), side("val_tokens"));
    assert!(!train.is_empty() && !val.is_empty(), "{train:?} {val:?}");
    assert!(train.is_disjoint(&val));
    let used: BTreeSet<&str> = train.iter().chain(&val).map(String::as_str).collect();
    assert_eq!(
        used, pool,
        "every accepted train and val sample, on one side"
    );
    // The state digests are the ones run.json checks on resume.
    let runfile: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("run.json")).unwrap()).unwrap();
    assert_eq!(runfile["train_samples"], train.len());
    assert_eq!(runfile["val_samples"], val.len());
    assert!(j["history"][0]["val_pgm"].is_number());
    assert_eq!(t["train_digest"], runfile["train_digest"]);
    assert_eq!(t["val_digest"], runfile["val_digest"]);
    let parent = hex::encode(sha2::Sha256::digest(
        std::fs::read(run.join("init.model")).unwrap(),
    ));
    assert_eq!(t["init_model_sha256"], parent.as_str());
    assert_eq!(t["source"]["kind"], "project");
    // What it learned from: the parent's data (not recorded for this tiny one), then the
    // project's samples.
    let trained_on = best.provenance.trained_on.as_ref().unwrap();
    assert_eq!(trained_on.len(), 2, "{trained_on:?}");
    assert!(trained_on[0].data.contains("not recorded"));
    assert!(trained_on[1].data.starts_with("project "), "{trained_on:?}");
    // Another share is other data: the resume is refused, naming why.
    let err = regseg(&[
        "train",
        "--project",
        s(&project),
        "--out",
        s(&run),
        "--resume",
        "--val-share",
        "0.3",
        "--splits",
        "train,val",
    ]);
    assert!(!err.status.success());
    assert!(
        String::from_utf8_lossy(&err.stderr).contains("the data differs from the run's"),
        "{}",
        String::from_utf8_lossy(&err.stderr)
    );
}
