//! Writes drafts on a worker thread, so the PNG encode and the fsyncs of an autosave never
//! stall a painting frame. Saves and discards keep their order (one channel, one thread),
//! so a discard after a submit cannot be overtaken by an older save.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::{self, JoinHandle};

use crate::core::drafts::DraftStore;
use crate::core::mask::Mask;

enum Job {
    Save {
        token: String,
        mask: Mask,
        base_revision: Option<u32>,
        time_spent: f64,
    },
    Discard {
        token: String,
    },
}

/// What a job came to: a save's time, or why it failed (naming the file).
pub enum Written {
    Saved { token: String, saved_at: String },
    Discarded,
    Failed { token: String, error: String },
}

pub struct DraftWriter {
    jobs: Option<Sender<Job>>,
    results: Receiver<Written>,
    worker: Option<JoinHandle<()>>,
}

impl DraftWriter {
    pub fn spawn(store: DraftStore, wake: impl Fn() + Send + 'static) -> DraftWriter {
        let (job_tx, job_rx) = channel::<Job>();
        let (res_tx, res_rx) = channel();
        let worker = thread::Builder::new()
            .name("draft-writer".into())
            .spawn(move || {
                while let Ok(job) = job_rx.recv() {
                    let written = match job {
                        Job::Save {
                            token,
                            mask,
                            base_revision,
                            time_spent,
                        } => match store.save(&token, &mask, base_revision, time_spent) {
                            Ok(saved_at) => Written::Saved { token, saved_at },
                            Err(e) => Written::Failed {
                                token,
                                error: e.to_string(),
                            },
                        },
                        Job::Discard { token } => match store.discard(&token) {
                            Ok(()) => Written::Discarded,
                            Err(e) => Written::Failed {
                                token,
                                error: e.to_string(),
                            },
                        },
                    };
                    if res_tx.send(written).is_err() {
                        break;
                    }
                    wake();
                }
            })
            .ok();
        DraftWriter {
            jobs: worker.is_some().then_some(job_tx),
            results: res_rx,
            worker,
        }
    }

    pub fn save(&self, token: &str, mask: Mask, base_revision: Option<u32>, time_spent: f64) {
        self.send(Job::Save {
            token: token.to_string(),
            mask,
            base_revision,
            time_spent,
        });
    }

    pub fn discard(&self, token: &str) {
        self.send(Job::Discard {
            token: token.to_string(),
        });
    }

    fn send(&self, job: Job) {
        // Without a worker (the thread could not start) nothing is written; `poll` then
        // never reports a save, and the status bar keeps saying the draft is unsaved.
        if let Some(tx) = &self.jobs {
            let _ = tx.send(job);
        }
    }

    pub fn poll(&self) -> Vec<Written> {
        self.results.try_iter().collect()
    }

    /// Waits until every job sent so far is written (on exit).
    pub fn flush(&mut self) -> Vec<Written> {
        self.jobs = None;
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
        self.poll()
    }
}

impl Drop for DraftWriter {
    fn drop(&mut self) {
        // Let queued saves finish: dropping the app must not lose what it was asked to keep.
        self.flush();
    }
}
