//! One way to run work off the UI thread: [`Task`] spawns a named thread, hands the worker
//! a [`Reporter`] (progress values, the cancel flag), catches a panic so it becomes an
//! error instead of a spinner that never stops, reports a worker that vanished without an
//! answer (a dropped channel) as an error too, and wakes the UI on every progress value
//! and on completion. Every worker in the app runs through it: one-shot jobs (an import,
//! the roster, a file dialog, statistics, an export) and long-lived loops (the draft
//! writer, the image decoders), whose `Task` is then their supervisor.
//!
//! The UI polls: [`Task::poll`] never blocks and answers the result once.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::thread::JoinHandle;

/// What wakes the UI (for the app, `egui::Context::request_repaint`).
pub type Wake = Arc<dyn Fn() + Send + Sync>;

/// The waker of an egui context.
pub fn waker(ctx: &egui::Context) -> Wake {
    let ctx = ctx.clone();
    Arc::new(move || ctx.request_repaint())
}

/// Why a task gave no result.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TaskError {
    /// The worker panicked (with its message).
    Panicked { task: String, message: String },
    /// The worker ended without answering (its thread could not start or died).
    Vanished { task: String },
}

impl std::fmt::Display for TaskError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TaskError::Panicked { task, message } => {
                write!(f, "the {task} worker failed: {message}")
            }
            TaskError::Vanished { task } => {
                write!(f, "the {task} worker stopped without an answer")
            }
        }
    }
}

impl std::error::Error for TaskError {}

/// The worker's side: sends progress (waking the UI) and reads the cancel flag.
pub struct Reporter<P> {
    tx: Sender<P>,
    cancel: Arc<AtomicBool>,
    wake: Wake,
}

impl<P> Reporter<P> {
    /// Sends a progress value and wakes the UI. Returns false once nobody listens (the
    /// task was dropped), which a loop can take as a reason to stop.
    pub fn progress(&self, value: P) -> bool {
        let sent = self.tx.send(value).is_ok();
        (self.wake)();
        sent
    }

    /// Whether the UI asked the work to stop.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// The cancel flag itself, for core functions that take one.
    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }
}

/// Work running on its own thread: `T` is its result, `P` its progress values.
pub struct Task<T, P = ()> {
    name: String,
    progress_rx: Receiver<P>,
    result_rx: Receiver<Result<T, TaskError>>,
    cancel: Arc<AtomicBool>,
    latest: Option<P>,
    /// Set once the result has been answered.
    finished: bool,
    thread: Option<JoinHandle<()>>,
}

impl<T: Send + 'static, P: Send + 'static> Task<T, P> {
    /// Runs `work` on a thread named `name`, waking `ctx` on progress and completion.
    pub fn spawn(
        name: &str,
        ctx: &egui::Context,
        work: impl FnOnce(&Reporter<P>) -> T + Send + 'static,
    ) -> Task<T, P> {
        Task::spawn_waking(name, waker(ctx), work)
    }

    /// Runs `work` on a thread named `name`, calling `wake` on progress and completion.
    pub fn spawn_waking(
        name: &str,
        wake: Wake,
        work: impl FnOnce(&Reporter<P>) -> T + Send + 'static,
    ) -> Task<T, P> {
        let (progress_tx, progress_rx) = channel();
        let (result_tx, result_rx) = channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let reporter = Reporter {
            tx: progress_tx,
            cancel: Arc::clone(&cancel),
            wake: Arc::clone(&wake),
        };
        let task_name = name.to_string();
        let thread = std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || {
                let result = catch_unwind(AssertUnwindSafe(|| work(&reporter))).map_err(|p| {
                    TaskError::Panicked {
                        task: task_name,
                        message: panic_message(p.as_ref()),
                    }
                });
                // Progress sent before the result is read before it: the reporter's
                // channel is drained first by `poll`.
                drop(reporter);
                let _ = result_tx.send(result);
                wake();
            });
        // A thread that cannot start drops its closure, and with it the sender: `poll`
        // then answers `Vanished`.
        Task {
            name: name.to_string(),
            progress_rx,
            result_rx,
            cancel,
            latest: None,
            finished: false,
            thread: thread.ok(),
        }
    }
}

impl<T, P> Task<T, P> {
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Asks the worker to stop (it reads the flag when it can).
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Whether the result has been answered by `poll`.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// The latest progress value received (kept by `poll`).
    pub fn progress(&self) -> Option<&P> {
        self.latest.as_ref()
    }

    /// Every progress value received since the last call, oldest first, and the result
    /// once the worker is done (for a worker whose progress values are answers, like the
    /// draft writer's). Values taken here are not kept as `progress()`. Never blocks.
    pub fn poll_updates(&mut self) -> (Vec<P>, Option<Result<T, TaskError>>) {
        let mut updates: Vec<P> = self.progress_rx.try_iter().collect();
        let end = self.take_result();
        if end.is_some() {
            updates.extend(self.progress_rx.try_iter());
        }
        (updates, end)
    }

    /// The result, once, when the worker is done; `None` while it runs (and after the
    /// result was answered). Never blocks.
    pub fn poll(&mut self) -> Option<Result<T, TaskError>> {
        self.latest = self.progress_rx.try_iter().last().or(self.latest.take());
        let end = self.take_result();
        if end.is_some() {
            // Progress sent just before the end.
            self.latest = self.progress_rx.try_iter().last().or(self.latest.take());
        }
        end
    }

    fn take_result(&mut self) -> Option<Result<T, TaskError>> {
        if self.finished {
            return None;
        }
        let answer = match self.result_rx.try_recv() {
            Ok(result) => result,
            Err(TryRecvError::Empty) => return None,
            Err(TryRecvError::Disconnected) => Err(TaskError::Vanished {
                task: self.name.clone(),
            }),
        };
        self.finished = true;
        Some(answer)
    }

    /// Waits for the worker's thread to end (on exit, after its inputs are closed). The
    /// result, if not yet answered, stays for `poll`.
    pub fn join(&mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A panic's message (`panic!("...")` gives a `&str` or a `String`).
fn panic_message(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "it panicked".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::time::{Duration, Instant};

    fn counting() -> (Wake, Arc<AtomicUsize>) {
        let n = Arc::new(AtomicUsize::new(0));
        let m = Arc::clone(&n);
        (
            Arc::new(move || {
                m.fetch_add(1, Ordering::SeqCst);
            }),
            n,
        )
    }

    fn wait_for<T, P>(task: &mut Task<T, P>) -> Result<T, TaskError> {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(r) = task.poll() {
                return r;
            }
            assert!(Instant::now() < deadline, "the task did not finish");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    #[test]
    fn answers_the_result_once_and_wakes_the_ui() {
        let (wake, woken) = counting();
        let mut task: Task<u32> = Task::spawn_waking("adder", wake, |_| 40 + 2);
        assert_eq!(wait_for(&mut task), Ok(42));
        assert!(task.is_finished());
        assert_eq!(task.poll(), None, "answered once");
        task.join();
        assert!(woken.load(Ordering::SeqCst) >= 1);
    }

    #[test]
    fn the_worker_thread_has_the_name_given() {
        let mut task: Task<Option<String>> =
            Task::spawn_waking("named-worker", Arc::new(|| {}), |_| {
                std::thread::current().name().map(str::to_string)
            });
        assert_eq!(wait_for(&mut task), Ok(Some("named-worker".into())));
    }

    #[test]
    fn a_panic_is_an_error_with_its_message() {
        let mut task: Task<u32> =
            Task::spawn_waking("boom", Arc::new(|| {}), |_| panic!("disk on fire"));
        let err = wait_for(&mut task).unwrap_err();
        assert_eq!(
            err,
            TaskError::Panicked {
                task: "boom".into(),
                message: "disk on fire".into()
            }
        );
        assert_eq!(err.to_string(), "the boom worker failed: disk on fire");
        let mut task: Task<u32> =
            Task::spawn_waking("fmt", Arc::new(|| {}), |_| panic!("{} of {}", 3, 4));
        assert!(
            wait_for(&mut task)
                .unwrap_err()
                .to_string()
                .contains("3 of 4")
        );
    }

    #[test]
    fn a_worker_that_never_answers_is_an_error() {
        // The result channel is dropped without a send, as when the thread cannot start.
        let (progress_tx, progress_rx) = channel::<()>();
        let (result_tx, result_rx) = channel::<Result<u32, TaskError>>();
        drop((progress_tx, result_tx));
        let mut task = Task {
            name: "ghost".into(),
            progress_rx,
            result_rx,
            cancel: Arc::new(AtomicBool::new(false)),
            latest: None,
            finished: false,
            thread: None,
        };
        assert_eq!(
            task.poll(),
            Some(Err(TaskError::Vanished {
                task: "ghost".into()
            }))
        );
    }

    #[test]
    fn cancel_reaches_the_worker() {
        let mut task: Task<u32> = Task::spawn_waking("spinner", Arc::new(|| {}), |r| {
            let mut turns = 0;
            while !r.cancelled() {
                turns += 1;
                std::thread::sleep(Duration::from_millis(1));
            }
            turns
        });
        std::thread::sleep(Duration::from_millis(20));
        assert_eq!(task.poll(), None, "still running");
        task.cancel();
        assert!(task.is_cancelled());
        assert!(wait_for(&mut task).is_ok());
    }

    #[test]
    fn progress_is_kept_in_order_and_wakes_the_ui() {
        let (wake, woken) = counting();
        let (go_tx, go_rx) = channel::<()>();
        let mut task: Task<&str, u32> = Task::spawn_waking("counter", wake, move |r| {
            for i in 1..=3 {
                r.progress(i);
            }
            go_rx.recv().ok();
            r.progress(4);
            "done"
        });
        let deadline = Instant::now() + Duration::from_secs(10);
        while task.progress() != Some(&3) {
            assert_eq!(task.poll(), None, "waits for go");
            assert!(Instant::now() < deadline);
            std::thread::sleep(Duration::from_millis(1));
        }
        go_tx.send(()).unwrap();
        assert_eq!(wait_for(&mut task), Ok("done"));
        assert_eq!(task.progress(), Some(&4), "the last value before the end");
        // Four progress values and the end each woke the UI.
        assert_eq!(woken.load(Ordering::SeqCst), 5);
    }

    #[test]
    fn updates_can_be_taken_one_by_one() {
        let mut task: Task<(), String> = Task::spawn_waking("writer", Arc::new(|| {}), |r| {
            r.progress("a".into());
            r.progress("b".into());
        });
        task.join();
        let (updates, end) = task.poll_updates();
        assert_eq!(updates, vec!["a".to_string(), "b".to_string()]);
        assert_eq!(end, Some(Ok(())));
        assert_eq!(task.poll_updates(), (vec![], None));
        assert_eq!(task.progress(), None, "taken, not kept");
    }
}
