//! Model proposals for the annotate view: one worker thread owns the model (loaded on the
//! first request), reads each asked-for image, and answers the S x S probability map,
//! from the on-disk proposal cache (`core::proposal_cache`, shared with `regseg
//! preannotate`) when it is there, else by running the model (backbone features cached
//! per image in memory). The UI never waits: it sends requests and polls answers.
//!
//! The sample on screen goes first; the queue's neighbours are asked for after it, so the
//! next proposal is ready when the annotator gets there. Cancel drops the request in
//! flight: its answer is neither shown nor cached (a forward pass cannot be cut short, so
//! the worker checks before it writes or answers).

use std::collections::{HashMap, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use regseg_core::project_models::ModelChoice;
use regseg_core::proposal_cache::{ProbabilityMap, ProposalCache};
use regseg_model::preannotate::{Preannotator, image_hash};
use regseg_model::preprocess::load_image;
use regseg_model::torchscript::{CodeConsent, NotConsented};
use regseg_text::model_header::TrainedOn;

use super::task::{Reporter, Task, Wake};

/// One sample to propose a mask for.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub token: String,
    pub image: PathBuf,
    pub command: String,
}

/// What the worker says.
#[derive(Clone, Debug)]
pub enum Answer {
    /// The model is loaded: its file's SHA-256, its default threshold and what it
    /// learned from.
    Model {
        digest: String,
        threshold: f64,
        trained_on: Option<Vec<TrainedOn>>,
    },
    /// The model could not be loaded (every request fails until another is chosen).
    ModelFailed(String),
    /// The model is a TorchScript module the user has not said yes to (the message says
    /// what loading it means); nothing was loaded.
    NeedsYes(String),
    /// Working on `token`.
    Started {
        token: String,
    },
    Ready {
        token: String,
        command: String,
        map: Arc<ProbabilityMap>,
        /// Seconds the worker took (0 for the disk cache).
        seconds: f64,
        from_disk: bool,
    },
    Failed {
        token: String,
        message: String,
    },
}

/// What the annotate view knows about one sample's proposal.
#[derive(Clone, Debug)]
pub enum Proposal {
    Queued,
    Running {
        since: Instant,
    },
    Ready {
        command: String,
        map: Arc<ProbabilityMap>,
        seconds: f64,
        from_disk: bool,
    },
    Failed(String),
}

/// The queue the worker takes from: the front is next.
/// The backbone features the window keeps: the samples around the shown one (a `demo`
/// image's take 1.3 MB, an `rnr` one's 13 MB); `regseg preannotate` keeps more.
const FEATURE_CACHE_BYTES: usize = 32 << 20;

/// Finished proposals kept in memory (a `demo` map is 200 kB, an `rnr` one 800 kB).
const KEPT_ANSWERS: usize = 16;

#[derive(Default)]
struct Pending {
    queue: VecDeque<Request>,
}

/// The proposals of one model, and the worker that makes them.
pub struct Proposals {
    model: ModelChoice,
    requests: Arc<Mutex<Pending>>,
    nudge: Sender<()>,
    /// Bumped by Cancel: answers for older generations are dropped by the worker.
    generation: Arc<AtomicU64>,
    worker: Task<(), Answer>,
    pub by_token: HashMap<String, Proposal>,
    /// The loaded model's digest and default threshold, once known.
    pub digest: Option<String>,
    pub default_threshold: Option<f64>,
    /// What the loaded model learned from (`None`: not recorded, or not loaded yet).
    pub trained_on: Option<Vec<TrainedOn>>,
    pub model_error: Option<String>,
    /// Set when the model is a TorchScript module waiting for the user's yes.
    pub needs_yes: Option<String>,
}

impl Proposals {
    /// Starts the worker for `model` (a model file, or a TorchScript module as far as
    /// `consent` goes: one without the user's yes runs code nobody agreed to, and is
    /// answered [`Answer::NeedsYes`]); proposals are cached under
    /// `cache_root/<model sha256>/`.
    pub fn start(
        model: ModelChoice,
        consent: CodeConsent,
        cache_root: PathBuf,
        wake: Wake,
    ) -> Proposals {
        let requests = Arc::new(Mutex::new(Pending::default()));
        let generation = Arc::new(AtomicU64::new(0));
        let (nudge, woken) = channel();
        let worker = {
            let (requests, generation, model) = (
                Arc::clone(&requests),
                Arc::clone(&generation),
                model.clone(),
            );
            Task::spawn_waking("preannotate", wake, move |r: &Reporter<Answer>| {
                work(
                    &model,
                    &consent,
                    &cache_root,
                    &requests,
                    &generation,
                    &woken,
                    r,
                )
            })
        };
        Proposals {
            model,
            requests,
            nudge,
            generation,
            worker,
            by_token: HashMap::new(),
            digest: None,
            default_threshold: None,
            trained_on: None,
            model_error: None,
            needs_yes: None,
        }
    }

    pub fn model_path(&self) -> &PathBuf {
        &self.model.path
    }

    pub fn model(&self) -> &ModelChoice {
        &self.model
    }

    /// Asks for proposals: `first` before everything queued, `then` (the neighbours)
    /// after it. Samples already proposed or on their way are not asked again.
    pub fn request(&mut self, first: Option<Request>, then: Vec<Request>) {
        let asked: Vec<String> = first.iter().chain(&then).map(|r| r.token.clone()).collect();
        let mut p = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(r) = first {
            let known = matches!(
                self.by_token.get(&r.token),
                Some(Proposal::Ready { command, .. }) if *command == r.command
            ) || matches!(self.by_token.get(&r.token), Some(Proposal::Running { .. }));
            if !known {
                p.queue.retain(|q| q.token != r.token);
                self.by_token.insert(r.token.clone(), Proposal::Queued);
                p.queue.push_front(r);
            }
        }
        for r in then {
            if self.by_token.contains_key(&r.token) {
                continue;
            }
            self.by_token.insert(r.token.clone(), Proposal::Queued);
            p.queue.push_back(r);
        }
        drop(p);
        self.forget_old_answers(&asked);
        let _ = self.nudge.send(());
    }

    /// Keeps at most `KEPT_ANSWERS` finished proposals in memory: past that, only those of
    /// the samples just asked for (the rest are on disk, a step back reads them again).
    fn forget_old_answers(&mut self, asked: &[String]) {
        let finished = |p: &Proposal| matches!(p, Proposal::Ready { .. } | Proposal::Failed(_));
        if self.by_token.values().filter(|p| finished(p)).count() > KEPT_ANSWERS {
            self.by_token
                .retain(|token, p| !finished(p) || asked.contains(token));
        }
    }

    /// Drops everything queued and the answer in flight; the samples go back to "not
    /// asked" (no half result is kept).
    pub fn cancel(&mut self) {
        self.generation.fetch_add(1, Ordering::SeqCst);
        self.requests
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .queue
            .clear();
        self.by_token
            .retain(|_, p| !matches!(p, Proposal::Queued | Proposal::Running { .. }));
    }

    /// Whether anything is queued or running.
    pub fn busy(&self) -> bool {
        self.by_token
            .values()
            .any(|p| matches!(p, Proposal::Queued | Proposal::Running { .. }))
    }

    /// Takes the worker's answers (never blocks). Returns the tokens that became ready.
    pub fn poll(&mut self) -> Vec<String> {
        let (answers, end) = self.worker.poll_updates();
        let mut ready = Vec::new();
        for a in answers {
            let asks_yes = matches!(a, Answer::NeedsYes(_));
            match a {
                Answer::Model {
                    digest,
                    threshold,
                    trained_on,
                } => {
                    self.digest = Some(digest);
                    self.default_threshold = Some(threshold);
                    self.trained_on = trained_on;
                    self.model_error = None;
                }
                Answer::ModelFailed(m) | Answer::NeedsYes(m) => {
                    if asks_yes {
                        self.needs_yes = Some(m.clone());
                    }
                    self.model_error = Some(m.clone());
                    for p in self.by_token.values_mut() {
                        if matches!(p, Proposal::Queued | Proposal::Running { .. }) {
                            *p = Proposal::Failed(m.clone());
                        }
                    }
                }
                Answer::Started { token } => {
                    if let Some(p @ Proposal::Queued) = self.by_token.get_mut(&token) {
                        *p = Proposal::Running {
                            since: Instant::now(),
                        };
                    }
                }
                Answer::Ready {
                    token,
                    command,
                    map,
                    seconds,
                    from_disk,
                } => {
                    // An answer for a cancelled sample is not kept.
                    if self.by_token.contains_key(&token) {
                        self.by_token.insert(
                            token.clone(),
                            Proposal::Ready {
                                command,
                                map,
                                seconds,
                                from_disk,
                            },
                        );
                        ready.push(token);
                    }
                }
                Answer::Failed { token, message } => {
                    if self.by_token.contains_key(&token) {
                        self.by_token.insert(token, Proposal::Failed(message));
                    }
                }
            }
        }
        if let Some(end) = end {
            let why = match end {
                Err(e) => e.to_string(),
                Ok(()) => "the pre-annotation worker stopped".into(),
            };
            self.model_error = Some(why.clone());
            for p in self.by_token.values_mut() {
                if matches!(p, Proposal::Queued | Proposal::Running { .. }) {
                    *p = Proposal::Failed(why.clone());
                }
            }
        }
        ready
    }
}

impl Drop for Proposals {
    fn drop(&mut self) {
        self.worker.cancel();
        let _ = self.nudge.send(());
    }
}

/// The worker: loads the model on the first request, then serves the queue's front.
fn work(
    choice: &ModelChoice,
    consent: &CodeConsent,
    cache_root: &std::path::Path,
    requests: &Mutex<Pending>,
    generation: &AtomicU64,
    woken: &Receiver<()>,
    r: &Reporter<Answer>,
) {
    let mut model: Option<Result<(Preannotator, ProposalCache), String>> = None;
    loop {
        if r.cancelled() {
            return;
        }
        let next = requests
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .queue
            .pop_front();
        let Some(req) = next else {
            match woken.recv_timeout(Duration::from_millis(500)) {
                Ok(()) | Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => return,
            }
        };
        let loaded = model.get_or_insert_with(|| {
            let device = regseg_model::device::choose().unwrap_or(tch::Device::Cpu);
            let model_path = &choice.path;
            let mut asks = false;
            let m = Preannotator::open(model_path, device, consent)
                .map_err(|e| {
                    asks = e.downcast_ref::<NotConsented>().is_some();
                    format!("{}: {e:#}", model_path.display())
                })
                .and_then(|p| match &choice.sha256 {
                    Some(want) if want != p.digest() => Err(format!(
                        "{}: this file is not the model {} names (SHA-256 {}, expected {want}); \
                         copy the team's file again or choose the model anew in the Dashboard",
                        model_path.display(),
                        choice.origin,
                        p.digest()
                    )),
                    _ => Ok(p),
                });
            match &m {
                Ok(p) => {
                    r.progress(Answer::Model {
                        digest: p.digest().to_string(),
                        threshold: p.threshold(),
                        trained_on: p.trained_on(),
                    });
                }
                Err(e) if asks => {
                    r.progress(Answer::NeedsYes(e.clone()));
                }
                Err(e) => {
                    r.progress(Answer::ModelFailed(e.clone()));
                }
            }
            m.map(|mut p| {
                p.set_cache_bytes(FEATURE_CACHE_BYTES);
                let cache = ProposalCache::new(cache_root, p.digest());
                (p, cache)
            })
        });
        let (pre, cache) = match loaded {
            Ok(x) => x,
            Err(e) => {
                r.progress(Answer::Failed {
                    token: req.token,
                    message: e.clone(),
                });
                continue;
            }
        };
        let asked_at = generation.load(Ordering::SeqCst);
        r.progress(Answer::Started {
            token: req.token.clone(),
        });
        let answer = propose_one(pre, cache, &req, || {
            generation.load(Ordering::SeqCst) != asked_at
        });
        if generation.load(Ordering::SeqCst) != asked_at {
            continue;
        }
        if !r.progress(answer) {
            return;
        }
    }
}

fn propose_one(
    pre: &mut Preannotator,
    cache: &ProposalCache,
    req: &Request,
    cancelled: impl Fn() -> bool,
) -> Answer {
    let t0 = Instant::now();
    let failed = |message: String| Answer::Failed {
        token: req.token.clone(),
        message,
    };
    let bytes = match std::fs::read(&req.image) {
        Ok(b) => b,
        Err(e) => return failed(format!("{}: {e}", req.image.display())),
    };
    let hash = image_hash(&bytes);
    if let Some(map) = cache.get(&hash, &req.command) {
        return Answer::Ready {
            token: req.token.clone(),
            command: req.command.clone(),
            map: Arc::new(map),
            seconds: 0.0,
            from_disk: true,
        };
    }
    let image = match load_image(&req.image) {
        Ok(i) => i,
        Err(e) => return failed(format!("{e:#}")),
    };
    let proposal = match pre.propose(&image, &hash, &req.command) {
        Ok(p) => p,
        Err(e) => return failed(format!("the model failed: {e:#}")),
    };
    let map = ProbabilityMap {
        size: proposal.prediction.size,
        values: proposal.prediction.probabilities,
    };
    // Cancelled while the model ran: nothing is written.
    if !cancelled() {
        let _ = cache.put(&hash, &req.command, &map);
    }
    Answer::Ready {
        token: req.token.clone(),
        command: req.command.clone(),
        map: Arc::new(map),
        seconds: t0.elapsed().as_secs_f64(),
        from_disk: false,
    }
}

pub use regseg_core::proposal_cache::mask_from;

/// The heatmap as RGBA (S x S): a warm colour whose opacity follows the probability, and
/// the pixels above the threshold outlined brighter.
pub fn heatmap_rgba(map: &ProbabilityMap, threshold: f32) -> Vec<u8> {
    let mut out = Vec::with_capacity(map.values.len() * 4);
    for &p in &map.values {
        let p = p.clamp(0.0, 1.0);
        let above = p > threshold;
        let (r, g, b) = if above {
            (255, 190, 40)
        } else {
            (255, 60, 160)
        };
        let a = (p * 200.0) as u8;
        out.extend_from_slice(&[r, g, b, a]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mask_is_the_map_above_the_threshold_at_image_size() {
        let map = ProbabilityMap {
            size: 2,
            values: vec![0.9, 0.1, 0.6, 0.4],
        };
        let m = mask_from(&map, 0.5, 4, 2);
        assert_eq!(m.as_bytes(), &[1, 1, 0, 0, 1, 1, 0, 0]);
        let m = mask_from(&map, 0.05, 4, 2);
        assert_eq!(m.count_foreground(), 8);
        let rgba = heatmap_rgba(&map, 0.5);
        assert_eq!(rgba.len(), 16);
        assert_eq!(rgba[3], 180);
    }
}
