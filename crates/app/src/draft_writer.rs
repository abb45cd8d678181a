//! Writes drafts on a worker thread, so the PNG encode and the fsyncs of an autosave never
//! stall a painting frame. Saves and discards keep their order (one channel, one thread),
//! so a discard after a submit cannot be overtaken by an older save. The thread is a
//! [`Task`] whose progress values are the answers; a writer that panicked is reported
//! once (`Written::Stopped`) and every later save stays unconfirmed (kept in memory by the
//! shell).

use std::sync::mpsc::{Sender, channel};

use super::task::{Task, Wake};
use regseg_core::drafts::DraftStore;
use regseg_core::mask::Mask;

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
    Saved {
        token: String,
        saved_at: String,
    },
    Discarded,
    Failed {
        token: String,
        error: String,
    },
    /// The writer itself stopped (it panicked): nothing more will be written.
    Stopped {
        error: String,
    },
}

pub struct DraftWriter {
    jobs: Option<Sender<Job>>,
    worker: Task<(), Written>,
}

impl DraftWriter {
    pub fn spawn(store: DraftStore, wake: Wake) -> DraftWriter {
        let (job_tx, job_rx) = channel::<Job>();
        let worker = Task::spawn_waking("draft-writer", wake, move |r| {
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
                if !r.progress(written) {
                    break;
                }
            }
        });
        DraftWriter {
            jobs: Some(job_tx),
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
        // Without a worker (the thread could not start, or stopped) nothing is written;
        // `poll` then never reports a save, and the status bar keeps saying the draft is
        // unsaved.
        if let Some(tx) = &self.jobs {
            let _ = tx.send(job);
        }
    }

    /// The answers so far; a stopped writer is said once, after its last answers.
    pub fn poll(&mut self) -> Vec<Written> {
        let (mut out, end) = self.worker.poll_updates();
        // The writer ends only when `flush` closes its channel; ending before is a failure.
        if let Some(end) = end
            && self.jobs.is_some()
        {
            self.jobs = None;
            out.push(Written::Stopped {
                error: match end {
                    Ok(()) => "the draft writer stopped".into(),
                    Err(e) => e.to_string(),
                },
            });
        }
        out
    }

    /// Waits until every job sent so far is written (on exit).
    pub fn flush(&mut self) -> Vec<Written> {
        self.jobs = None;
        self.worker.join();
        self.worker.poll_updates().0
    }
}

impl Drop for DraftWriter {
    fn drop(&mut self) {
        // Let queued saves finish: dropping the app must not lose what it was asked to keep.
        self.flush();
    }
}
