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

#[cfg(test)]
mod tests {
    use super::*;

    /// The fuzzer's seeds: small files torch 2.13 wrote (`fuzz/seeds/torch_file/`).
    fn seed(name: &str) -> Vec<u8> {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fuzz/seeds/torch_file")
            .join(name);
        std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    #[test]
    fn reads_what_torch_save_wrote_in_both_formats_alike() {
        let (zip, legacy) = (seed("bare_zip.pth"), seed("checkpoint_legacy.pth"));
        let a = state_dict(&zip).unwrap();
        let b = state_dict(&legacy).unwrap();
        assert_eq!((a.format, b.format), (Format::Zip, Format::Legacy));
        assert_eq!(a.module_prefixes, 4);
        assert!(a.checkpoint_keys.is_empty());
        assert_eq!(b.checkpoint_keys, ["epoch", "best_pred"]);
        let names: Vec<&str> = a.tensors.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "conv1.weight",
                "bn1.running_var",
                "bn1.num_batches_tracked",
                "fc.weight"
            ]
        );
        // The same tensors, whichever format; the transposed view comes out row-major.
        assert_eq!(a.tensors, b.tensors);
        let (_, fc) = &a.tensors[3];
        assert_eq!((fc.dtype, fc.shape.as_slice()), (Dtype::F32, &[4, 3][..]));
        let (_, count) = &a.tensors[2];
        assert_eq!(count.dtype, Dtype::I64);
        assert_eq!(count.data.as_ref(), 3i64.to_le_bytes());
        let deeplab = seed("deeplab_zip.pth.tar");
        let d = state_dict(&deeplab).unwrap();
        let dtypes: Vec<Dtype> = d.tensors.iter().map(|(_, t)| t.dtype).collect();
        assert_eq!(dtypes, [Dtype::F16, Dtype::F64]);
        assert_eq!(d.tensors[0].0, "backbone.conv1.weight");
    }

    #[test]
    fn refuses_other_files_and_cut_ones_with_a_reason() {
        let e = state_dict(b"{\"not\": \"torch\"}").err().unwrap();
        assert!(e.contains("not a file torch.save wrote"), "{e}");
        let zip = seed("bare_zip.pth");
        let e = state_dict(&zip[..zip.len() - 30]).err().unwrap();
        assert!(e.starts_with("zip"), "{e}");
        let legacy = seed("checkpoint_legacy.pth");
        for cut in [10, 200, legacy.len() - 5] {
            assert!(state_dict(&legacy[..cut]).is_err(), "cut at {cut}");
        }
    }

    proptest::proptest! {
        /// Real files with bytes changed: errors, never a panic.
        #[test]
        fn changed_files_never_panic(
            which in 0usize..3,
            edits in proptest::collection::vec((proptest::num::usize::ANY, proptest::num::u8::ANY), 1..8),
        ) {
            let name = ["bare_zip.pth", "checkpoint_legacy.pth", "deeplab_zip.pth.tar"][which];
            let mut bytes = seed(name);
            let n = bytes.len();
            for (at, b) in edits {
                bytes[at % n] = b;
            }
            let _ = state_dict(&bytes);
        }
    }
}
