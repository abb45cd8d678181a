//! Decodes images on worker threads, ahead of time, so the UI never waits on disk or JPEG
//! decoding and stepping to the next or previous sample shows its image at once.
//!
//! Two kinds of work share one queue (a `Mutex` + `Condvar`): the image to show now
//! (`request`) and images the user will probably want next (`prefetch`). A request goes
//! ahead of every prefetch; a newer request replaces an older one not yet started, and a
//! newer prefetch list replaces the pending one, so holding down "next" never builds a
//! backlog of images nobody looks at. Decoded images land in an LRU cache bounded by
//! bytes, owned by the UI side (no lock on the hit path). Decode errors are answered, not
//! cached: a missing file may appear (a drive mounted) and retrying costs little.
//!
//! Workers wake the UI (`wake`, e.g. `ctx.request_repaint`) only when they answer the
//! current request; prefetched images wait in the queue until the next call files them.
//!
//! The workers are a pool on one queue, so they keep their own loop, but each runs as a
//! [`Task`], which supervises it: a worker that panicked outside the decoder (which
//! catches its own panics) is seen by `poll`, and once none is left the awaited image is
//! answered with the reason instead of loading forever.

use std::collections::{HashSet, VecDeque};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};

use super::task::{Task, Wake};

/// Four 1600 x 900 RGBA images: the current one, the two ahead and the one behind that
/// are prefetched (each held once more by the view while shown, as its RGB copy and
/// texture).
pub const DEFAULT_CACHE_BYTES: usize = 24 << 20;

/// Two workers: a request starts at once even while the other decodes a prefetch.
const WORKERS: usize = 2;

/// A decoded image, RGBA8, row-major.
pub struct DecodedImage {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// The answer to one request: the key it was asked with and the image or why not.
pub struct Loaded {
    pub key: String,
    pub result: Result<Arc<DecodedImage>, String>,
}

struct Job {
    key: String,
    path: PathBuf,
}

struct Finished {
    key: String,
    result: Result<Arc<DecodedImage>, String>,
}

/// Everything the workers and the UI side share, behind one lock.
#[derive(Default)]
struct Queue {
    shutdown: bool,
    /// The requested image, not yet started.
    request: Option<Job>,
    /// The key the UI waits for: requested, not in the cache, not yet answered.
    wanted: Option<String>,
    prefetch: VecDeque<Job>,
    /// Keys a worker is decoding.
    in_flight: HashSet<String>,
    /// Decoded (or failed), not yet filed by the UI side.
    finished: Vec<Finished>,
    /// Test hooks: `paused` keeps workers from taking jobs; `hold` stops a worker between
    /// taking a job and decoding it; `started` logs the keys in the order taken.
    #[cfg(test)]
    paused: bool,
    #[cfg(test)]
    hold: bool,
    #[cfg(test)]
    started: Vec<String>,
    /// Test hook: the next worker to take a job panics (outside the decoder).
    #[cfg(test)]
    crash: bool,
}

struct Shared {
    queue: Mutex<Queue>,
    work: Condvar,
    wake: Wake,
    decodes: AtomicUsize,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Queue> {
        // Nothing panics while holding the lock (decoding runs outside it, and its panics
        // are caught), so a poisoned queue is still consistent.
        self.queue.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn wait<'a>(&self, guard: MutexGuard<'a, Queue>) -> MutexGuard<'a, Queue> {
        self.work
            .wait(guard)
            .unwrap_or_else(PoisonError::into_inner)
    }
}

pub struct ImageLoader {
    shared: Arc<Shared>,
    workers: Vec<Task<()>>,
    /// Why the workers stopped, once every one has (then nothing more is decoded).
    stopped: Option<String>,
    cache: Lru,
    cache_bytes: usize,
    /// Answers for the next `poll`.
    ready: Vec<Loaded>,
    /// The last requested key: the image on screen, which the cache never evicts.
    current: Option<String>,
}

impl ImageLoader {
    /// Starts the workers. `wake` is called when a requested image is ready (e.g.
    /// `ctx.request_repaint`); the cache holds at most about `cache_bytes` of decoded
    /// pixels (the current image stays even when it alone is larger).
    pub fn spawn(wake: impl Fn() + Send + Sync + 'static, cache_bytes: usize) -> ImageLoader {
        ImageLoader::spawn_with(Arc::new(wake), cache_bytes, WORKERS, Queue::default())
    }

    fn spawn_with(wake: Wake, cache_bytes: usize, workers: usize, queue: Queue) -> ImageLoader {
        let shared = Arc::new(Shared {
            queue: Mutex::new(queue),
            work: Condvar::new(),
            wake: Arc::clone(&wake),
            decodes: AtomicUsize::new(0),
        });
        let workers = (0..workers)
            .map(|i| {
                let shared = Arc::clone(&shared);
                Task::spawn_waking(&format!("image-loader-{i}"), Arc::clone(&wake), move |_| {
                    work(&shared)
                })
            })
            .collect();
        ImageLoader {
            shared,
            workers,
            stopped: None,
            cache: Lru::default(),
            cache_bytes,
            ready: Vec::new(),
            current: None,
        }
    }

    /// Asks for the image to show now. From the cache it is answered by the next `poll`;
    /// otherwise it is decoded before any prefetch. Only the latest request is answered:
    /// an earlier one not answered yet is dropped (if it was being decoded, the result
    /// still goes to the cache).
    pub fn request(&mut self, key: String, path: PathBuf) {
        let shared = Arc::clone(&self.shared);
        let mut q = shared.lock();
        self.file_finished(&mut q);
        self.ready.clear();
        q.request = None;
        q.wanted = None;
        self.current = Some(key.clone());
        if let Some(image) = self.cache.get(&key) {
            drop(q);
            self.ready.push(Loaded {
                key,
                result: Ok(image),
            });
            (shared.wake)();
            return;
        }
        q.prefetch.retain(|job| job.key != key);
        q.wanted = Some(key.clone());
        if self.stopped.is_some() {
            // Nobody is left to decode it: answered (with why) by the next `poll`.
            drop(q);
            (shared.wake)();
            return;
        }
        // Already being decoded (a prefetch that the user caught up with): wait for it.
        if !q.in_flight.contains(&key) {
            q.request = Some(Job { key, path });
            drop(q);
            shared.work.notify_all();
        }
    }

    /// Replaces the list of images to decode ahead, most wanted first. Images already
    /// cached, being decoded or requested are skipped; the previous list's images not yet
    /// started are dropped. Prefetched images go to the cache only, never to `poll`.
    pub fn prefetch(&mut self, items: Vec<(String, PathBuf)>) {
        let shared = Arc::clone(&self.shared);
        let mut q = shared.lock();
        self.file_finished(&mut q);
        // Keep what is wanted next away from eviction: touch it, most wanted last.
        for (key, _) in items.iter().rev() {
            self.cache.touch(key);
        }
        q.prefetch.clear();
        let mut seen = HashSet::new();
        for (key, path) in items {
            let skip = self.cache.contains(&key)
                || q.in_flight.contains(&key)
                || q.request.as_ref().is_some_and(|job| job.key == key)
                || !seen.insert(key.clone());
            if !skip {
                q.prefetch.push_back(Job { key, path });
            }
        }
        let any = !q.prefetch.is_empty();
        drop(q);
        if any {
            shared.work.notify_all();
        }
    }

    /// Answers to requests that arrived since the last call (at most one per request);
    /// also files finished prefetches into the cache.
    pub fn poll(&mut self) -> Vec<Loaded> {
        let shared = Arc::clone(&self.shared);
        let mut q = shared.lock();
        self.file_finished(&mut q);
        self.supervise(&mut q);
        drop(q);
        std::mem::take(&mut self.ready)
    }

    /// Why no image can be decoded any more (every worker stopped), if so.
    pub fn stopped(&self) -> Option<&str> {
        self.stopped.as_deref()
    }

    /// Notes workers that ended; once none is left, answers the awaited image (now and
    /// every later request) with why, so the view says it instead of loading forever.
    fn supervise(&mut self, q: &mut Queue) {
        let mut last_error = None;
        for worker in &mut self.workers {
            if let Some(end) = worker.poll() {
                last_error = Some(match end {
                    Ok(()) => format!("the {} worker stopped", worker.name()),
                    Err(e) => e.to_string(),
                });
            }
        }
        if self.stopped.is_none() && self.workers.iter().all(Task::is_finished) {
            self.stopped = Some(last_error.unwrap_or_else(|| "the image workers stopped".into()));
        }
        if let Some(why) = &self.stopped
            && let Some(key) = q.wanted.take()
        {
            q.request = None;
            self.ready.push(Loaded {
                key,
                result: Err(format!("images cannot be decoded: {why}")),
            });
        }
    }

    /// Bytes of decoded pixels in the cache.
    pub fn cached_bytes(&self) -> usize {
        self.cache.bytes
    }

    /// Images in the cache.
    pub fn cached_len(&self) -> usize {
        self.cache.entries.len()
    }

    /// Moves finished work into the cache, answers the awaited request, trims the cache.
    fn file_finished(&mut self, q: &mut Queue) {
        for Finished { key, result } in std::mem::take(&mut q.finished) {
            if let Ok(image) = &result {
                self.cache.insert(key.clone(), Arc::clone(image));
            }
            if q.wanted.as_deref() == Some(key.as_str()) {
                q.wanted = None;
                self.ready.push(Loaded { key, result });
            }
        }
        self.cache
            .evict_to(self.cache_bytes, self.current.as_deref());
    }
}

impl Drop for ImageLoader {
    /// Stops the workers and waits for them: at most the decode each has in hand.
    fn drop(&mut self) {
        self.shared.lock().shutdown = true;
        self.shared.work.notify_all();
        for worker in &mut self.workers {
            worker.join();
        }
    }
}

/// A worker: takes the request first, else the next prefetch, decodes it outside the
/// lock, hands it back; exits on shutdown.
fn work(shared: &Shared) {
    let mut q = shared.lock();
    loop {
        if q.shutdown {
            return;
        }
        let Some(job) = next_job(&mut q) else {
            q = shared.wait(q);
            continue;
        };
        q.in_flight.insert(job.key.clone());
        #[cfg(test)]
        {
            if std::mem::take(&mut q.crash) {
                drop(q);
                panic!("test crash in the image loader");
            }
            q.started.push(job.key.clone());
            while q.hold && !q.shutdown {
                q = shared.wait(q);
            }
        }
        drop(q);

        shared.decodes.fetch_add(1, Ordering::Relaxed);
        let result = decode(&job.path).map(Arc::new);

        q = shared.lock();
        q.in_flight.remove(&job.key);
        let answers = q.wanted.as_deref() == Some(job.key.as_str());
        q.finished.push(Finished {
            key: job.key,
            result,
        });
        if answers {
            drop(q);
            (shared.wake)();
            q = shared.lock();
        }
    }
}

fn next_job(q: &mut Queue) -> Option<Job> {
    #[cfg(test)]
    if q.paused {
        return None;
    }
    if let Some(job) = q.request.take() {
        return Some(job);
    }
    while let Some(job) = q.prefetch.pop_front() {
        let done = q.in_flight.contains(&job.key) || q.finished.iter().any(|f| f.key == job.key);
        if !done {
            return Some(job);
        }
    }
    None
}

/// Reads and decodes an image file of any format the `image` crate is built with (the
/// format is taken from the content, not the extension). Never panics.
fn decode(path: &Path) -> Result<DecodedImage, String> {
    let decoded = catch_unwind(AssertUnwindSafe(|| -> Result<DecodedImage, String> {
        let reader = image::ImageReader::open(path)
            .and_then(|r| r.with_guessed_format())
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => format!("{}: image not found", path.display()),
                _ => format!("{}: cannot read image: {e}", path.display()),
            })?;
        let rgba = reader
            .decode()
            .map_err(|e| format!("{}: cannot decode image: {e}", path.display()))?
            .into_rgba8();
        Ok(DecodedImage {
            width: rgba.width(),
            height: rgba.height(),
            rgba: rgba.into_raw(),
        })
    }));
    decoded.unwrap_or_else(|_| Err(format!("{}: the image decoder crashed", path.display())))
}

/// Decoded images, least recently used first. A linear scan is fine: the byte bound keeps
/// it to about a dozen entries.
#[derive(Default)]
struct Lru {
    entries: Vec<(String, Arc<DecodedImage>)>,
    bytes: usize,
}

impl Lru {
    fn position(&self, key: &str) -> Option<usize> {
        self.entries.iter().position(|(k, _)| k == key)
    }

    fn contains(&self, key: &str) -> bool {
        self.position(key).is_some()
    }

    /// The image for `key`, now the most recently used.
    fn get(&mut self, key: &str) -> Option<Arc<DecodedImage>> {
        self.touch(key);
        self.entries
            .last()
            .filter(|(k, _)| k == key)
            .map(|(_, image)| Arc::clone(image))
    }

    fn touch(&mut self, key: &str) {
        if let Some(i) = self.position(key) {
            let entry = self.entries.remove(i);
            self.entries.push(entry);
        }
    }

    fn insert(&mut self, key: String, image: Arc<DecodedImage>) {
        if let Some(i) = self.position(&key) {
            let (_, old) = self.entries.remove(i);
            self.bytes -= old.rgba.len();
        }
        self.bytes += image.rgba.len();
        self.entries.push((key, image));
    }

    /// Drops least recently used images until at most `max` bytes remain, sparing
    /// `keep`.
    fn evict_to(&mut self, max: usize, keep: Option<&str>) {
        while self.bytes > max {
            let Some(i) = self
                .entries
                .iter()
                .position(|(k, _)| Some(k.as_str()) != keep)
            else {
                break;
            };
            let (_, old) = self.entries.remove(i);
            self.bytes -= old.rgba.len();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Weak;
    use std::thread;
    use std::time::{Duration, Instant};

    const W: u32 = 10;
    const H: u32 = 10;
    const IMAGE_BYTES: usize = (W * H * 4) as usize;

    /// Writes `names` as small distinct PNGs; returns `(key, path)` for each.
    fn images(dir: &Path, names: &[&str]) -> Vec<(String, PathBuf)> {
        names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let path = dir.join(format!("{name}.png"));
                image::RgbaImage::from_fn(W, H, |x, y| {
                    image::Rgba([i as u8, x as u8, y as u8, 255])
                })
                .save(&path)
                .unwrap();
                (name.to_string(), path)
            })
            .collect()
    }

    fn loader(cache_bytes: usize) -> ImageLoader {
        ImageLoader::spawn(|| {}, cache_bytes)
    }

    /// One worker, taking no jobs until `resume`.
    fn paused_loader(cache_bytes: usize) -> ImageLoader {
        let queue = Queue {
            paused: true,
            ..Queue::default()
        };
        ImageLoader::spawn_with(Arc::new(|| {}), cache_bytes, 1, queue)
    }

    impl ImageLoader {
        fn set_hooks(&self, paused: bool, hold: bool) {
            let mut q = self.shared.lock();
            q.paused = paused;
            q.hold = hold;
            drop(q);
            self.shared.work.notify_all();
        }
        fn decodes(&self) -> usize {
            self.shared.decodes.load(Ordering::Relaxed)
        }
        fn started(&self) -> Vec<String> {
            self.shared.lock().started.clone()
        }
        fn idle(&self) -> bool {
            let q = self.shared.lock();
            q.request.is_none() && q.prefetch.is_empty() && q.in_flight.is_empty()
        }
    }

    fn until(what: &str, mut done: impl FnMut() -> bool) {
        let deadline = Instant::now() + Duration::from_secs(10);
        while !done() {
            assert!(Instant::now() < deadline, "timed out waiting for {what}");
            thread::sleep(Duration::from_millis(1));
        }
    }

    /// Polls until an answer arrives.
    fn answer(loader: &mut ImageLoader) -> Loaded {
        let mut got = Vec::new();
        until("an answer", || {
            got = loader.poll();
            !got.is_empty()
        });
        assert_eq!(got.len(), 1, "one answer per request");
        got.pop().unwrap()
    }

    fn request(loader: &mut ImageLoader, item: &(String, PathBuf)) {
        loader.request(item.0.clone(), item.1.clone());
    }

    #[test]
    fn request_is_decoded_and_answered_once() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a"]);
        let mut loader = loader(DEFAULT_CACHE_BYTES);
        request(&mut loader, &imgs[0]);
        let got = answer(&mut loader);
        assert_eq!(got.key, "a");
        let img = got.result.unwrap();
        assert_eq!((img.width, img.height, img.rgba.len()), (W, H, IMAGE_BYTES));
        assert_eq!(&img.rgba[4 * 3..4 * 4], &[0, 3, 0, 255]);
        thread::sleep(Duration::from_millis(20));
        assert!(loader.poll().is_empty());
    }

    #[test]
    fn a_cache_hit_is_answered_by_the_next_poll_without_decoding() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a", "b"]);
        let mut loader = loader(DEFAULT_CACHE_BYTES);
        request(&mut loader, &imgs[0]);
        answer(&mut loader);
        request(&mut loader, &imgs[1]);
        answer(&mut loader);
        assert_eq!(loader.decodes(), 2);

        // Back to "a": no waiting, no decoding.
        request(&mut loader, &imgs[0]);
        let got = loader.poll();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].key, "a");
        assert!(got[0].result.is_ok());
        assert_eq!(loader.decodes(), 2);
        assert_eq!(
            (loader.cached_len(), loader.cached_bytes()),
            (2, 2 * IMAGE_BYTES)
        );
    }

    #[test]
    fn a_prefetched_image_is_a_cache_hit_and_not_decoded_twice() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a", "b"]);
        let mut loader = loader(DEFAULT_CACHE_BYTES);
        loader.prefetch(imgs.clone());
        until("prefetches", || {
            loader.poll();
            loader.cached_len() == 2
        });
        // Prefetches are never answered.
        assert!(loader.poll().is_empty());
        loader.prefetch(imgs.clone());
        request(&mut loader, &imgs[1]);
        assert_eq!(loader.poll()[0].key, "b");
        thread::sleep(Duration::from_millis(20));
        assert_eq!(loader.decodes(), 2);
    }

    #[test]
    fn a_request_for_an_image_being_prefetched_waits_for_that_decode() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a"]);
        let mut loader = paused_loader(DEFAULT_CACHE_BYTES);
        loader.set_hooks(false, true);
        loader.prefetch(imgs.clone());
        until("the prefetch to start", || loader.started().len() == 1);
        request(&mut loader, &imgs[0]);
        loader.prefetch(imgs.clone());
        loader.set_hooks(false, false);
        let got = answer(&mut loader);
        assert_eq!(got.key, "a");
        until("idle", || loader.idle());
        assert_eq!(loader.decodes(), 1);
        assert_eq!(loader.started(), ["a"]);
    }

    #[test]
    fn the_request_jumps_the_prefetch_queue() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["p1", "p2", "p3", "r"]);
        let mut loader = paused_loader(DEFAULT_CACHE_BYTES);
        loader.prefetch(imgs[..3].to_vec());
        request(&mut loader, &imgs[3]);
        loader.set_hooks(false, false);
        assert_eq!(answer(&mut loader).key, "r");
        until("prefetches", || {
            loader.poll();
            loader.cached_len() == 4
        });
        assert_eq!(loader.started(), ["r", "p1", "p2", "p3"]);
    }

    #[test]
    fn a_new_prefetch_list_replaces_the_pending_one() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a", "b", "c", "d"]);
        let mut loader = paused_loader(DEFAULT_CACHE_BYTES);
        loader.prefetch(imgs[..2].to_vec());
        loader.prefetch(vec![imgs[2].clone(), imgs[3].clone(), imgs[2].clone()]);
        loader.set_hooks(false, false);
        until("prefetches", || {
            loader.poll();
            loader.idle() && loader.cached_len() == 2
        });
        assert_eq!(loader.started(), ["c", "d"]);
        assert_eq!(loader.decodes(), 2);
    }

    #[test]
    fn only_the_latest_request_is_answered() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a", "b"]);
        let mut loader = paused_loader(DEFAULT_CACHE_BYTES);
        request(&mut loader, &imgs[0]);
        request(&mut loader, &imgs[1]);
        loader.set_hooks(false, false);
        assert_eq!(answer(&mut loader).key, "b");
        until("idle", || loader.idle());
        assert!(loader.poll().is_empty());
        assert_eq!(loader.started(), ["b"]);
    }

    #[test]
    fn eviction_keeps_the_cache_within_its_byte_bound() {
        let dir = tempfile::tempdir().unwrap();
        let names = ["a", "b", "c", "d", "e"];
        let imgs = images(dir.path(), &names);
        let cap = 2 * IMAGE_BYTES + IMAGE_BYTES / 2;
        let mut loader = loader(cap);
        for item in &imgs {
            request(&mut loader, item);
            answer(&mut loader);
            assert!(loader.cached_bytes() <= cap, "{}", loader.cached_bytes());
        }
        assert_eq!(loader.cached_len(), 2);
        // "d" and "e" stayed (most recently used); "a" was evicted and decodes again.
        request(&mut loader, &imgs[3]);
        assert_eq!(loader.poll().len(), 1);
        assert_eq!(loader.decodes(), 5);
        request(&mut loader, &imgs[0]);
        answer(&mut loader);
        assert_eq!(loader.decodes(), 6);
    }

    #[test]
    fn prefetching_a_cached_image_keeps_it_from_eviction() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a", "b", "c", "d"]);
        let mut loader = loader(3 * IMAGE_BYTES + IMAGE_BYTES / 2);
        for item in &imgs[..3] {
            request(&mut loader, item);
            answer(&mut loader);
        }
        // "a" is the least recently used, but wanted next: "b" goes when "d" arrives.
        loader.prefetch(vec![imgs[0].clone(), imgs[3].clone()]);
        until("the prefetch", || {
            loader.poll();
            loader.idle() && loader.cached_len() == 3 && loader.decodes() == 4
        });
        request(&mut loader, &imgs[0]);
        assert_eq!(loader.poll().len(), 1, "a is still cached");
        request(&mut loader, &imgs[1]);
        answer(&mut loader);
        assert_eq!(loader.decodes(), 5, "b was evicted");
    }

    #[test]
    fn the_current_image_is_never_evicted() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a", "b"]);
        let mut loader = loader(IMAGE_BYTES / 2);
        request(&mut loader, &imgs[0]);
        assert!(answer(&mut loader).result.is_ok());
        assert_eq!(loader.cached_len(), 1, "kept although over the bound");
        request(&mut loader, &imgs[0]);
        assert_eq!(loader.poll().len(), 1);
        request(&mut loader, &imgs[1]);
        answer(&mut loader);
        assert_eq!(loader.cached_len(), 1);
        assert_eq!(loader.cached_bytes(), IMAGE_BYTES);
    }

    #[test]
    fn a_missing_or_corrupt_file_is_an_error_naming_it_and_not_cached() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("missing.jpg");
        let corrupt = dir.path().join("corrupt.jpg");
        std::fs::write(&corrupt, b"\xff\xd8\xff\xe0 not really a jpeg").unwrap();
        let mut loader = loader(DEFAULT_CACHE_BYTES);

        loader.request("m".into(), missing.clone());
        let err = answer(&mut loader).result.err().unwrap();
        assert!(err.contains(&missing.display().to_string()), "{err}");
        assert!(err.contains("not found"), "{err}");

        loader.request("c".into(), corrupt.clone());
        let err = answer(&mut loader).result.err().unwrap();
        assert!(err.contains(&corrupt.display().to_string()), "{err}");

        assert_eq!(loader.cached_len(), 0);
        loader.request("m".into(), missing);
        assert!(answer(&mut loader).result.is_err());
        assert_eq!(loader.decodes(), 3);
    }

    #[test]
    fn wake_is_called_for_answers() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a"]);
        let wakes = Arc::new(AtomicUsize::new(0));
        let counter = Arc::clone(&wakes);
        let mut loader = ImageLoader::spawn(
            move || {
                counter.fetch_add(1, Ordering::Relaxed);
            },
            DEFAULT_CACHE_BYTES,
        );
        request(&mut loader, &imgs[0]);
        until("a wake", || wakes.load(Ordering::Relaxed) == 1);
        assert_eq!(loader.poll().len(), 1);
        request(&mut loader, &imgs[0]);
        assert_eq!(wakes.load(Ordering::Relaxed), 2, "a cache hit wakes too");
    }

    #[test]
    fn dropping_the_loader_ends_its_workers() {
        let dir = tempfile::tempdir().unwrap();
        let imgs = images(dir.path(), &["a", "b", "c"]);
        let weak: Vec<Weak<Shared>> = (0..20)
            .map(|i| {
                let mut loader = loader(DEFAULT_CACHE_BYTES);
                if i % 2 == 0 {
                    // Dropped with work queued and in flight.
                    loader.prefetch(imgs.clone());
                    request(&mut loader, &imgs[0]);
                }
                Arc::downgrade(&loader.shared)
            })
            .collect();
        // The workers held the shared state; it is gone only once every one has exited.
        assert!(weak.iter().all(|w| w.upgrade().is_none()));

        // A worker held between taking a job and decoding it exits too.
        let held = paused_loader(DEFAULT_CACHE_BYTES);
        held.set_hooks(false, true);
        let mut held = held;
        held.prefetch(imgs.clone());
        until("the prefetch to start", || held.started().len() == 1);
        let weak = Arc::downgrade(&held.shared);
        drop(held);
        assert!(weak.upgrade().is_none());
    }

    #[test]
    fn a_crashed_worker_pool_answers_the_request_with_why() {
        let dir = tempfile::tempdir().unwrap();
        let items = images(dir.path(), &["a", "b"]);
        let queue = Queue {
            crash: true,
            ..Queue::default()
        };
        let mut loader = ImageLoader::spawn_with(Arc::new(|| {}), 1 << 20, 1, queue);
        request(&mut loader, &items[0]);
        let got = answer(&mut loader);
        assert_eq!(got.key, "a");
        let err = got.result.err().expect("an error, not an image");
        assert!(err.contains("test crash in the image loader"), "{err}");
        assert!(loader.stopped().is_some());
        // Later requests are answered at once too.
        request(&mut loader, &items[1]);
        assert!(answer(&mut loader).result.is_err());
    }
}
