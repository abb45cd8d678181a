//! Where each format keeps the pickle and the storages' bytes, and a tensor's elements
//! taken out of its storage.

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::Cursor;

use safetensors::Dtype;

use super::RawTensor;
use super::pickle::{self, Obj, Pickle, TensorRef, Value};

/// A file's object pickle and its storages' bytes by key.
pub struct Archive<'a> {
    pub pickle: Pickle,
    pub storages: HashMap<String, &'a [u8]>,
}

/// The legacy format's first pickle: `0x1950a86a20f9469cfc6c` as `LONG1`.
const LEGACY_MAGIC: [u8; 10] = [0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19];
const LEGACY_PROTOCOL: i64 = 1001;

/// The zip format: `<name>/data.pkl` and `<name>/data/<key>` entries, stored uncompressed.
pub fn zip(bytes: &[u8]) -> Result<Archive<'_>, String> {
    let mut z = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| format!("zip: {e}"))?;
    let mut pkl = None;
    let mut storages = HashMap::new();
    for i in 0..z.len() {
        let f = z
            .by_index_raw(i)
            .map_err(|e| format!("zip entry {i}: {e}"))?;
        let name = f.name().to_string();
        let Some((_, rest)) = name.split_once('/') else {
            continue;
        };
        let start = usize::try_from(f.data_start()).unwrap_or(usize::MAX);
        let len = usize::try_from(f.size()).unwrap_or(usize::MAX);
        let Some(data) = start.checked_add(len).and_then(|end| bytes.get(start..end)) else {
            return Err(format!("zip entry {name} runs past the end of the file"));
        };
        let wanted = rest == "data.pkl" || rest == "byteorder" || rest.starts_with("data/");
        if wanted && f.compression() != zip::CompressionMethod::Stored {
            return Err(format!(
                "zip entry {name} is compressed ({:?}); torch.save stores its entries",
                f.compression()
            ));
        }
        match rest {
            "data.pkl" => pkl = Some(data),
            "byteorder" if data != b"little" => {
                return Err(format!(
                    "byte order {:?}: only little-endian files are read",
                    String::from_utf8_lossy(data)
                ));
            }
            _ => {
                if let Some(key) = rest.strip_prefix("data/") {
                    storages.insert(key.to_string(), data);
                }
            }
        }
    }
    let pkl = pkl.ok_or("a zip without data.pkl: not a file torch.save wrote")?;
    let pickle = pickle::read(pkl, 0).map_err(|e| format!("data.pkl: {e}"))?;
    Ok(Archive { pickle, storages })
}

/// The legacy format: magic, protocol version, system info, the object, the storage keys,
/// then each storage as an element count (8 bytes, little-endian) and its bytes.
pub fn legacy(bytes: &[u8]) -> Result<Archive<'_>, String> {
    let magic = pickle::read(bytes, 0)?;
    if !matches!(&magic.root, Value::BigInt(b) if **b == LEGACY_MAGIC) {
        return Err("a pickle, but not one torch.save wrote (no torch magic number)".into());
    }
    let version = pickle::read(bytes, magic.end)?;
    if version.root != Value::Int(LEGACY_PROTOCOL) {
        return Err(format!(
            "torch legacy protocol {:?}, not {LEGACY_PROTOCOL}",
            version.root
        ));
    }
    let info = pickle::read(bytes, version.end)?;
    if let Some(Obj::Dict(d)) = info.obj(&info.root) {
        let little = d
            .iter()
            .find(|(k, _)| *k == Value::Str("little_endian".into()))
            .map(|(_, v)| v.clone());
        if little == Some(Value::Bool(false)) {
            return Err(
                "written on a big-endian machine: only little-endian files are read".into(),
            );
        }
    }
    let object = pickle::read(bytes, info.end)?;
    let keys = pickle::read(bytes, object.end)?;
    let key_list = match keys.obj(&keys.root) {
        Some(Obj::List(l)) => l.clone(),
        _ => return Err("the storage key list is not a list".into()),
    };
    // Each key's element size, from the storages the object names.
    let mut dtypes: HashMap<String, Dtype> = HashMap::new();
    for o in &object.objects {
        if let Obj::Storage(s) = o {
            dtypes.insert(s.key.clone(), s.dtype);
        }
    }
    let mut pos = keys.end;
    let mut storages = HashMap::new();
    for k in key_list {
        let Value::Str(key) = k else {
            return Err("a storage key that is not a string".into());
        };
        let dtype = dtypes
            .get(&*key)
            .ok_or_else(|| format!("storage {key} is listed but no tensor uses it"))?;
        let head = bytes
            .get(pos..pos + 8)
            .ok_or_else(|| format!("storage {key}: the file is cut short"))?;
        let numel = u64::from_le_bytes(head.try_into().unwrap_or_default());
        let len = usize::try_from(numel)
            .ok()
            .and_then(|n| n.checked_mul(dtype.size()))
            .ok_or_else(|| format!("storage {key}: {numel} elements"))?;
        let data = (pos + 8)
            .checked_add(len)
            .and_then(|end| bytes.get(pos + 8..end))
            .ok_or_else(|| {
                format!("storage {key}: {numel} elements, more than the file holds (cut short?)")
            })?;
        storages.insert(key.to_string(), data);
        pos += 8 + len;
    }
    Ok(Archive {
        pickle: object,
        storages,
    })
}

/// Bytes copied for tensors that are not one contiguous run of their storage; capped at
/// the file's size.
pub struct CopyBudget(pub usize);

/// The tensor's elements, borrowed from its storage when they are one contiguous run.
pub fn tensor_data<'a>(
    t: &TensorRef,
    storages: &HashMap<String, &'a [u8]>,
    budget: &mut CopyBudget,
) -> Result<RawTensor<'a>, String> {
    let s = &t.storage;
    let el = s.dtype.size();
    let data = storages
        .get(&s.key)
        .ok_or_else(|| format!("storage {} is not in the file", s.key))?;
    let have = data.len() / el;
    if !data.len().is_multiple_of(el) || have < s.numel {
        return Err(format!(
            "storage {} holds {} bytes, not {} elements of {:?}",
            s.key,
            data.len(),
            s.numel,
            s.dtype
        ));
    }
    let numel = t
        .shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or("a tensor whose size overflows")?;
    let raw = |data: Cow<'a, [u8]>| RawTensor {
        dtype: s.dtype,
        shape: t.shape.clone(),
        data,
    };
    if numel == 0 {
        return Ok(raw(Cow::Borrowed(&[])));
    }
    let last = t
        .shape
        .iter()
        .zip(&t.stride)
        .try_fold(t.offset, |a, (&d, &st)| {
            a.checked_add((d - 1).checked_mul(st)?)
        })
        .ok_or("a tensor whose strides overflow")?;
    if last >= have || numel > have {
        return Err(format!(
            "a tensor of {numel} elements (the last at {last}) in storage {} of {have}",
            s.key
        ));
    }
    if is_contiguous(&t.shape, &t.stride) {
        let start = t.offset * el;
        return Ok(raw(Cow::Borrowed(&data[start..start + numel * el])));
    }
    let bytes = numel * el;
    if bytes > budget.0 {
        return Err("strided tensors that copy more than the file holds".into());
    }
    budget.0 -= bytes;
    let mut out = Vec::with_capacity(bytes);
    let mut index = vec![0usize; t.shape.len()];
    for _ in 0..numel {
        let at = t.offset
            + index
                .iter()
                .zip(&t.stride)
                .map(|(i, s)| i * s)
                .sum::<usize>();
        out.extend_from_slice(&data[at * el..(at + 1) * el]);
        for d in (0..index.len()).rev() {
            index[d] += 1;
            if index[d] < t.shape[d] {
                break;
            }
            index[d] = 0;
        }
    }
    Ok(raw(Cow::Owned(out)))
}

/// Row-major strides (dimensions of size 1 may have any stride).
fn is_contiguous(shape: &[usize], stride: &[usize]) -> bool {
    let mut want = 1usize;
    for (&d, &s) in shape.iter().zip(stride).rev() {
        if d != 1 && s != want {
            return false;
        }
        want = want.saturating_mul(d);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::torch_file::pickle::StorageRef;

    fn t(offset: usize, shape: &[usize], stride: &[usize], numel: usize) -> TensorRef {
        TensorRef {
            storage: StorageRef {
                key: "0".into(),
                dtype: Dtype::I16,
                numel,
            },
            offset,
            shape: shape.to_vec(),
            stride: stride.to_vec(),
        }
    }

    #[test]
    fn views_are_taken_out_of_their_storage() {
        let bytes: Vec<u8> = (0..12i16).flat_map(|v| v.to_le_bytes()).collect();
        let st = HashMap::from([("0".to_string(), bytes.as_slice())]);
        let mut budget = CopyBudget(1000);
        let vals = |r: RawTensor| -> Vec<i16> {
            r.data
                .chunks(2)
                .map(|c| i16::from_le_bytes([c[0], c[1]]))
                .collect()
        };
        // A contiguous slice at an offset is borrowed.
        let r = tensor_data(&t(2, &[2, 3], &[3, 1], 12), &st, &mut budget).unwrap();
        assert!(matches!(r.data, Cow::Borrowed(_)));
        assert_eq!(vals(r), vec![2, 3, 4, 5, 6, 7]);
        // A transpose is copied in row-major order.
        let r = tensor_data(&t(0, &[3, 4], &[1, 3], 12), &st, &mut budget).unwrap();
        assert_eq!(vals(r), vec![0, 3, 6, 9, 1, 4, 7, 10, 2, 5, 8, 11]);
        assert_eq!(budget.0, 1000 - 24);
    }

    #[test]
    fn refuses_tensors_past_their_storage_or_larger_than_it() {
        let bytes = vec![0u8; 24];
        let st = HashMap::from([("0".to_string(), bytes.as_slice())]);
        let mut b = CopyBudget(1 << 30);
        let e = tensor_data(&t(10, &[3], &[1], 12), &st, &mut b)
            .err()
            .unwrap();
        assert!(e.contains("the last at 12"), "{e}");
        // Stride 0: a billion elements out of 12.
        let e = tensor_data(&t(0, &[1 << 30], &[0], 12), &st, &mut b)
            .err()
            .unwrap();
        assert!(e.contains("1073741824 elements"), "{e}");
        let e = tensor_data(&t(0, &[2], &[1], 13), &st, &mut b)
            .err()
            .unwrap();
        assert!(e.contains("not 13 elements"), "{e}");
        let e = tensor_data(&t(0, &[usize::MAX, 2], &[1, 1], 12), &st, &mut b)
            .err()
            .unwrap();
        assert!(e.contains("overflows"), "{e}");
        let mut small = CopyBudget(4);
        let e = tensor_data(&t(0, &[3, 4], &[1, 3], 12), &st, &mut small)
            .err()
            .unwrap();
        assert!(e.contains("copy more than the file"), "{e}");
    }
}
