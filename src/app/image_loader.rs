//! Decodes images on a worker thread so the UI never waits on disk or JPEG decoding.
//!
//! Requests go in through a channel; results come back through another, and the worker
//! asks egui for a repaint so the frame that shows them happens at once.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread;

/// A decoded image, RGBA8, row-major.
pub struct DecodedImage {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// The answer to one request: the key it was asked with and the image or why not.
pub struct Loaded {
    pub key: String,
    pub result: Result<DecodedImage, String>,
}

pub struct ImageLoader {
    requests: Sender<(String, PathBuf)>,
    results: Receiver<Loaded>,
}

impl ImageLoader {
    /// Starts the worker; `wake` is called after each result (e.g. `ctx.request_repaint`).
    pub fn spawn(wake: impl Fn() + Send + 'static) -> ImageLoader {
        let (req_tx, req_rx) = channel::<(String, PathBuf)>();
        let (res_tx, res_rx) = channel();
        thread::Builder::new()
            .name("image-loader".into())
            .spawn(move || {
                while let Ok((key, path)) = req_rx.recv() {
                    let result = decode(&path);
                    if res_tx.send(Loaded { key, result }).is_err() {
                        break;
                    }
                    wake();
                }
            })
            .expect("spawning the image loader thread");
        ImageLoader {
            requests: req_tx,
            results: res_rx,
        }
    }

    pub fn request(&self, key: String, path: PathBuf) {
        // A send fails only when the worker is gone; the image then stays "loading",
        // which the status bar shows.
        let _ = self.requests.send((key, path));
    }

    /// Results that arrived since the last call.
    pub fn poll(&self) -> Vec<Loaded> {
        self.results.try_iter().collect()
    }
}

fn decode(path: &std::path::Path) -> Result<DecodedImage, String> {
    let img = image::open(path).map_err(|e| match e {
        image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::NotFound => {
            format!("{}: image not found", path.display())
        }
        other => format!("{}: cannot read image: {other}", path.display()),
    })?;
    let rgba = img.to_rgba8();
    Ok(DecodedImage {
        width: rgba.width(),
        height: rgba.height(),
        rgba: rgba.into_raw(),
    })
}
