//! PyTorch's own files, read without Python: what `torch.save` writes, in the zip format
//! (torch >= 1.6, `archive/data.pkl` + `archive/data/<key>`) and the legacy format
//! (`_use_new_zipfile_serialization=False`: pickles one after another, then the raw
//! storages). No crate fitted (docs/model.md, "The authors' files"), so this is a small
//! reader of its own: [`pickle`] reads only what torch writes and calls nothing.
//!
//! A shared folder may hold hostile files, so every length, offset, shape and stride is
//! checked against the bytes that are there; a tensor never holds more elements than its
//! storage, and copies (strided tensors) are bounded by the file's size. Errors say what
//! is wrong; the caller names the file.

pub mod pickle;
pub mod state_dict;
mod storage;

use std::borrow::Cow;

use safetensors::Dtype;

pub use state_dict::{StateDict, state_dict};

/// One tensor of a file: element type, shape and little-endian bytes in row-major order.
#[derive(Debug, PartialEq)]
pub struct RawTensor<'a> {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    pub data: Cow<'a, [u8]>,
}

/// How a file is laid out, from its first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `torch.save` since torch 1.6: a zip archive.
    Zip,
    /// `torch.save(..., _use_new_zipfile_serialization=False)`: pickles.
    Legacy,
    /// A tar archive: torch < 0.4's format.
    OldTar,
    /// Anything else (a safetensors file is one).
    Other,
}

pub fn format_of(bytes: &[u8]) -> Format {
    if bytes.starts_with(b"PK\x03\x04") {
        Format::Zip
    } else if bytes.len() > 262 && &bytes[257..262] == b"ustar" {
        Format::OldTar
    } else if bytes.len() > 2 && bytes[0] == 0x80 && (2..=5).contains(&bytes[1]) {
        Format::Legacy
    } else {
        Format::Other
    }
}

/// Whether the bytes look like a file `torch.save` wrote (zip, legacy or the old tar).
pub fn is_torch_file(bytes: &[u8]) -> bool {
    matches!(
        format_of(bytes),
        Format::Zip | Format::Legacy | Format::OldTar
    )
}
