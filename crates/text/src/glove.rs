//! GloVe word vectors: stream the text format once, keep the project's vocabulary, cache it.
//!
//! The text format (docs/model.md): one word a line, `word v1 ... vD`, no header,
//! fields separated by ASCII spaces. The last D fields are the vector and everything before
//! them is the word, which may itself contain spaces (GloVe 840B has ". . ." and the like).
//!
//! Streaming never panics and never stops at a bad line: a line with fewer than D + 1
//! fields, a vector field that is not a finite number, a word that is not UTF-8 (the
//! 840B file has a few), or a second line for a word already kept, is counted and skipped
//! and reported with its line number (the first [`MAX_PROBLEMS`] of them). Line ends may be
//! `\n` or `\r\n`; trailing spaces are ignored. Only the vocabulary's lines have their
//! numbers parsed, which keeps a 5.6 GB pass fast; a line of the wrong length is reported
//! whatever its word.
//!
//! The subset is cached as safetensors: one F32 tensor `vectors` [n, D], and in the
//! metadata the format tag, D, the words (a JSON list, row order), the vocabulary words
//! that were looked for and not found, and a description of the source file. It is
//! written atomically (`atomic_file`). Lookups give `None` for a missing word;
//! [`GloveSubset::embed`] gives the model's input, with zeros for missing words and padding.

use std::collections::{HashMap, HashSet};
use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::text::Tokens;
use regseg_core::atomic_file::write_atomic;

/// The dimension of the GloVe 840B vectors.
pub const GLOVE_DIM: usize = 300;

/// How many problem lines a report lists (all are counted).
pub const MAX_PROBLEMS: usize = 100;

const FORMAT: &str = "regseg-glove-subset/1";
const TENSOR: &str = "vectors";

#[derive(Debug, thiserror::Error)]
pub enum GloveError {
    #[error("reading the GloVe file: {0}")]
    Io(#[from] io::Error),
    #[error("{0} words but {1} vector values for dimension {2}")]
    Shape(usize, usize, usize),
    #[error("the word {0:?} appears twice")]
    DuplicateWord(String),
    #[error("dimension must be at least 1")]
    ZeroDim,
    #[error("GloVe cache: {0}")]
    Cache(String),
}

/// Vectors for a set of words: row `i` of `vectors` (`dim` values) belongs to `words[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct GloveSubset {
    dim: usize,
    words: Vec<String>,
    vectors: Vec<f32>,
    /// Vocabulary words that were looked for and are not in the source (sorted).
    missing: Vec<String>,
    /// What the vectors came from (file name and size), for a cache's reader to check.
    source: String,
    index: HashMap<String, usize>,
    zeros: Vec<f32>,
}

impl GloveSubset {
    /// A subset from its parts: `vectors.len() == words.len() * dim`, words distinct.
    pub fn new(
        dim: usize,
        words: Vec<String>,
        vectors: Vec<f32>,
    ) -> Result<GloveSubset, GloveError> {
        if dim == 0 {
            return Err(GloveError::ZeroDim);
        }
        if Some(vectors.len()) != words.len().checked_mul(dim) {
            return Err(GloveError::Shape(words.len(), vectors.len(), dim));
        }
        let mut index = HashMap::with_capacity(words.len());
        for (i, w) in words.iter().enumerate() {
            if index.insert(w.clone(), i).is_some() {
                return Err(GloveError::DuplicateWord(w.clone()));
            }
        }
        Ok(GloveSubset {
            dim,
            words,
            vectors,
            missing: Vec::new(),
            source: String::new(),
            index,
            zeros: vec![0.0; dim],
        })
    }

    /// Records which vocabulary words were looked for and not found, and the source.
    pub fn with_provenance(mut self, mut missing: Vec<String>, source: String) -> GloveSubset {
        missing.sort();
        missing.dedup();
        self.missing = missing;
        self.source = source;
        self
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    pub fn len(&self) -> usize {
        self.words.len()
    }

    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// The words, in row order (the order of the source file).
    pub fn words(&self) -> &[String] {
        &self.words
    }

    /// All vectors, row-major [len, dim].
    pub fn vectors(&self) -> &[f32] {
        &self.vectors
    }

    /// Vocabulary words that the source did not have (sorted).
    pub fn missing(&self) -> &[String] {
        &self.missing
    }

    pub fn source(&self) -> &str {
        &self.source
    }

    /// The vector of `word`, exactly as spelt (case kept), if the subset has it.
    pub fn vector(&self, word: &str) -> Option<&[f32]> {
        let i = *self.index.get(word)?;
        Some(&self.vectors[i * self.dim..(i + 1) * self.dim])
    }

    /// The vector of `word`, or zeros (the spec's rule for words missing from GloVe).
    pub fn vector_or_zeros(&self, word: &str) -> &[f32] {
        self.vector(word).unwrap_or(&self.zeros)
    }

    /// Whether every word of `vocabulary` was looked for when this subset was made (it is
    /// either here or known to be missing), so a cache can serve that vocabulary.
    pub fn covers(&self, vocabulary: &HashSet<String>) -> bool {
        vocabulary
            .iter()
            .all(|w| self.index.contains_key(w) || self.missing.binary_search(w).is_ok())
    }

    /// The model's word input for one command: `tokens.words.len()` rows of `dim` values,
    /// zeros for padding (mask false) and for words the subset does not have.
    pub fn embed(&self, tokens: &Tokens) -> Vec<f32> {
        let mut out = Vec::with_capacity(tokens.words.len() * self.dim);
        for (word, &real) in tokens.words.iter().zip(&tokens.mask) {
            out.extend_from_slice(if real {
                self.vector_or_zeros(word)
            } else {
                &self.zeros
            });
        }
        out
    }

    /// The cache file's bytes (safetensors).
    pub fn to_safetensors(&self) -> Result<Vec<u8>, GloveError> {
        let bytes: Vec<u8> = self.vectors.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = safetensors::tensor::TensorView::new(
            safetensors::Dtype::F32,
            vec![self.words.len(), self.dim],
            &bytes,
        )
        .map_err(|e| GloveError::Cache(format!("{e:?}")))?;
        let json = |v: &[String]| serde_json::to_string(v).expect("strings serialise");
        let metadata: HashMap<String, String> = [
            ("format", FORMAT.to_string()),
            ("dim", self.dim.to_string()),
            ("words", json(&self.words)),
            ("missing", json(&self.missing)),
            ("source", self.source.clone()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        safetensors::tensor::serialize([(TENSOR, view)], &Some(metadata))
            .map_err(|e| GloveError::Cache(format!("{e:?}")))
    }

    /// Reads what [`GloveSubset::to_safetensors`] wrote; checks format, shape and words.
    pub fn from_safetensors(bytes: &[u8]) -> Result<GloveSubset, GloveError> {
        let bad = |m: &str| GloveError::Cache(m.to_string());
        let (_, header) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| GloveError::Cache(format!("not a safetensors file: {e:?}")))?;
        let meta = header
            .metadata()
            .as_ref()
            .ok_or_else(|| bad("no metadata"))?;
        let field = |k: &str| {
            meta.get(k)
                .ok_or_else(|| GloveError::Cache(format!("no {k:?} in metadata")))
        };
        if field("format")? != FORMAT {
            return Err(GloveError::Cache(format!(
                "format {:?}, expected {FORMAT:?}",
                field("format")?
            )));
        }
        let dim: usize = field("dim")?
            .parse()
            .map_err(|_| bad("dim is not a number"))?;
        let words: Vec<String> =
            serde_json::from_str(field("words")?).map_err(|_| bad("words is not a JSON list"))?;
        let missing: Vec<String> = serde_json::from_str(field("missing")?)
            .map_err(|_| bad("missing is not a JSON list"))?;
        let source = field("source")?.clone();
        let tensors = safetensors::SafeTensors::deserialize(bytes)
            .map_err(|e| GloveError::Cache(format!("{e:?}")))?;
        let view = tensors
            .tensor(TENSOR)
            .map_err(|_| bad("no `vectors` tensor"))?;
        if view.dtype() != safetensors::Dtype::F32 || view.shape() != [words.len(), dim] {
            return Err(GloveError::Cache(format!(
                "vectors are {:?} {:?}, expected F32 [{}, {dim}]",
                view.dtype(),
                view.shape(),
                words.len()
            )));
        }
        let vectors: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Ok(GloveSubset::new(dim, words, vectors)?.with_provenance(missing, source))
    }

    /// Writes the cache file atomically.
    pub fn save(&self, path: &Path) -> Result<(), GloveError> {
        write_atomic(path, &self.to_safetensors()?)?;
        Ok(())
    }

    /// Reads a cache file.
    pub fn load(path: &Path) -> Result<GloveSubset, GloveError> {
        GloveSubset::from_safetensors(&std::fs::read(path)?)
    }
}

/// What was wrong with a skipped line.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LineProblem {
    /// Fewer than dim + 1 space-separated fields (an empty line has 1).
    TooFewFields { line: u64, fields: usize },
    /// The word is not valid UTF-8 (it cannot be in a vocabulary of strings).
    NonUtf8Word { line: u64 },
    /// Vector field `field` (0-based) is not a finite number.
    BadNumber { line: u64, field: usize },
    /// A second line for a word already kept (the first one wins).
    Duplicate { line: u64, word: String },
}

/// What one pass over a GloVe file found.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GloveReport {
    pub lines: u64,
    pub bytes: u64,
    /// Words kept (vocabulary words found).
    pub kept: usize,
    /// Lines skipped, by cause.
    pub too_few_fields: u64,
    pub non_utf8_words: u64,
    pub bad_numbers: u64,
    pub duplicates: u64,
    /// The first [`MAX_PROBLEMS`] skipped lines.
    pub problems: Vec<LineProblem>,
    /// Vocabulary words not in the file (sorted).
    pub missing: Vec<String>,
}

impl GloveReport {
    fn problem(&mut self, p: LineProblem) {
        match &p {
            LineProblem::TooFewFields { .. } => self.too_few_fields += 1,
            LineProblem::NonUtf8Word { .. } => self.non_utf8_words += 1,
            LineProblem::BadNumber { .. } => self.bad_numbers += 1,
            LineProblem::Duplicate { .. } => self.duplicates += 1,
        }
        if self.problems.len() < MAX_PROBLEMS {
            self.problems.push(p);
        }
    }

    /// Every skipped line.
    pub fn skipped(&self) -> u64 {
        self.too_few_fields + self.non_utf8_words + self.bad_numbers + self.duplicates
    }
}

/// Streams a GloVe text file, keeping the vectors of `vocabulary`'s words (exact spelling)
/// in file order. Only I/O errors fail; bad lines are skipped and reported.
pub fn read_glove_subset(
    reader: impl BufRead,
    vocabulary: &HashSet<String>,
    dim: usize,
) -> Result<(GloveSubset, GloveReport), GloveError> {
    read_with_source(reader, vocabulary, dim, String::new())
}

/// [`read_glove_subset`] on a file; the subset's source names the file and its size.
pub fn read_glove_subset_file(
    path: &Path,
    vocabulary: &HashSet<String>,
    dim: usize,
) -> Result<(GloveSubset, GloveReport), GloveError> {
    let file = File::open(path)?;
    let size = file.metadata()?.len();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let reader = BufReader::with_capacity(1 << 20, file);
    read_with_source(reader, vocabulary, dim, format!("{name} ({size} bytes)"))
}

fn read_with_source(
    mut reader: impl BufRead,
    vocabulary: &HashSet<String>,
    dim: usize,
    source: String,
) -> Result<(GloveSubset, GloveReport), GloveError> {
    if dim == 0 {
        return Err(GloveError::ZeroDim);
    }
    let mut report = GloveReport::default();
    let mut words: Vec<String> = Vec::new();
    let mut vectors: Vec<f32> = Vec::new();
    let mut kept: HashSet<String> = HashSet::new();
    let mut row: Vec<f32> = Vec::with_capacity(dim);
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 14);
    loop {
        buf.clear();
        let n = reader.read_until(b'\n', &mut buf)?;
        if n == 0 {
            break;
        }
        report.lines += 1;
        report.bytes += n as u64;
        let line_no = report.lines;
        let mut line = &buf[..];
        while let [rest @ .., b'\n' | b'\r' | b' '] = line {
            line = rest;
        }
        let spaces = line.iter().filter(|&&b| b == b' ').count();
        if spaces < dim {
            report.problem(LineProblem::TooFewFields {
                line: line_no,
                fields: spaces + 1,
            });
            continue;
        }
        // The separator before the vector is the (spaces - dim)-th space (0-based).
        let sep = if spaces == dim {
            line.iter().position(|&b| b == b' ')
        } else {
            line.iter()
                .enumerate()
                .filter(|&(_, &b)| b == b' ')
                .nth(spaces - dim)
                .map(|(i, _)| i)
        }
        .expect("counted spaces exist");
        let Ok(word) = std::str::from_utf8(&line[..sep]) else {
            report.problem(LineProblem::NonUtf8Word { line: line_no });
            continue;
        };
        if !vocabulary.contains(word) {
            continue;
        }
        if kept.contains(word) {
            report.problem(LineProblem::Duplicate {
                line: line_no,
                word: word.to_string(),
            });
            continue;
        }
        row.clear();
        let mut bad = None;
        for (i, field) in line[sep + 1..].split(|&b| b == b' ').enumerate() {
            match std::str::from_utf8(field)
                .ok()
                .and_then(|s| s.parse::<f32>().ok())
                .filter(|v| v.is_finite())
            {
                Some(v) => row.push(v),
                None => {
                    bad = Some(i);
                    break;
                }
            }
        }
        if let Some(field) = bad {
            report.problem(LineProblem::BadNumber {
                line: line_no,
                field,
            });
            continue;
        }
        debug_assert_eq!(row.len(), dim);
        kept.insert(word.to_string());
        words.push(word.to_string());
        vectors.extend_from_slice(&row);
    }
    let mut missing: Vec<String> = vocabulary
        .iter()
        .filter(|w| !kept.contains(*w))
        .cloned()
        .collect();
    missing.sort();
    report.kept = words.len();
    report.missing = missing.clone();
    let subset = GloveSubset::new(dim, words, vectors)?.with_provenance(missing, source);
    Ok((subset, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::text::tokenize;

    fn vocab(words: &[&str]) -> HashSet<String> {
        words.iter().map(|w| w.to_string()).collect()
    }

    fn line(word: &[u8], values: &[f32]) -> Vec<u8> {
        let mut l = word.to_vec();
        for v in values {
            l.extend_from_slice(format!(" {v}").as_bytes());
        }
        l.push(b'\n');
        l
    }

    /// A dim-3 file: normal words, a word with spaces, a short line, a non-UTF-8 line, a
    /// bad number, a duplicate, CRLF and trailing spaces, no final newline.
    fn synthetic() -> Vec<u8> {
        let mut f = Vec::new();
        f.extend(line(b"the", &[0.1, 0.2, 0.3]));
        f.extend(line(b"car", &[1.0, -2.0, 3.5]));
        f.extend(line(b". . .", &[7.0, 8.0, 9.0]));
        f.extend(b"short 1.0 2.0\n");
        f.extend(line(b"caf\xe9", &[4.0, 4.0, 4.0]));
        f.extend(b"van 1.0 x 3.0\n");
        f.extend(line(b"car", &[9.0, 9.0, 9.0]));
        f.extend(b"Park 0.5 0.25 -1e-3 \r\n");
        f.extend(b"\n");
        f.extend(b"van 1 2 nan\n");
        f.extend(b"bin 1.5 2.5 3.5");
        f
    }

    #[test]
    fn streams_keeping_only_the_vocabulary_and_reports_bad_lines() {
        let v = vocab(&[
            "car", ". . .", "Park", "van", "bin", "short", "nowhere", "café",
        ]);
        let (subset, report) = read_glove_subset(&synthetic()[..], &v, 3).unwrap();
        assert_eq!(subset.words(), ["car", ". . .", "Park", "bin"]);
        assert_eq!(subset.vector("car"), Some(&[1.0, -2.0, 3.5][..]));
        assert_eq!(subset.vector(". . ."), Some(&[7.0, 8.0, 9.0][..]));
        assert_eq!(subset.vector("Park"), Some(&[0.5, 0.25, -1e-3][..]));
        assert_eq!(subset.vector("bin"), Some(&[1.5, 2.5, 3.5][..]));
        assert_eq!(subset.vector("park"), None);
        assert_eq!(subset.vector("the"), None, "not in the vocabulary");
        assert_eq!(report.lines, 11);
        assert_eq!(report.kept, 4);
        assert_eq!(
            report.problems,
            vec![
                LineProblem::TooFewFields { line: 4, fields: 3 },
                LineProblem::NonUtf8Word { line: 5 },
                LineProblem::BadNumber { line: 6, field: 1 },
                LineProblem::Duplicate {
                    line: 7,
                    word: "car".into()
                },
                LineProblem::TooFewFields { line: 9, fields: 1 },
                LineProblem::BadNumber { line: 10, field: 2 },
            ]
        );
        assert_eq!(report.skipped(), 6);
        assert_eq!(report.missing, ["café", "nowhere", "short", "van"]);
        assert_eq!(subset.missing(), report.missing);
        assert_eq!(report.bytes, synthetic().len() as u64);
        assert!(subset.covers(&v));
        assert!(!subset.covers(&vocab(&["car", "truck"])));
    }

    #[test]
    fn garbage_never_panics() {
        let inputs: [&[u8]; 6] = [
            b"",
            b"\n\n\n",
            b"   \n",
            b"\xff\xfe\xfd 1 2 3\n",
            b" 1 2 3\n",
            b"a  1 2 3",
        ];
        for input in inputs {
            let (s, _) = read_glove_subset(input, &vocab(&["a", "", " "]), 3).unwrap();
            assert!(s.len() <= 1);
        }
        // "a  1 2 3": the word is "a " (the last three fields are the vector).
        let (s, _) = read_glove_subset(&b"a  1 2 3"[..], &vocab(&["a "]), 3).unwrap();
        assert_eq!(s.vector("a "), Some(&[1.0, 2.0, 3.0][..]));
        assert!(read_glove_subset(&b""[..], &vocab(&[]), 0).is_err());
    }

    #[test]
    fn cache_round_trip_through_safetensors() {
        let v = vocab(&["car", ". . .", "Park", "zebra"]);
        let (subset, _) = read_glove_subset(&synthetic()[..], &v, 3).unwrap();
        let subset = subset.with_provenance(vec!["zebra".into()], "synthetic (9 bytes)".into());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("glove.safetensors");
        subset.save(&path).unwrap();
        let back = GloveSubset::load(&path).unwrap();
        assert_eq!(back, subset);
        assert_eq!(back.source(), "synthetic (9 bytes)");
        assert!(back.covers(&v));
        // Only the cache file is left (atomic write).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // An empty subset round-trips too.
        let empty = GloveSubset::new(300, vec![], vec![]).unwrap();
        assert_eq!(
            GloveSubset::from_safetensors(&empty.to_safetensors().unwrap()).unwrap(),
            empty
        );
    }

    #[test]
    fn bad_cache_files_are_errors() {
        assert!(GloveSubset::from_safetensors(b"").is_err());
        assert!(GloveSubset::from_safetensors(b"not a safetensors file at all").is_err());
        let other = safetensors::tensor::serialize(
            [(
                "vectors",
                safetensors::tensor::TensorView::new(
                    safetensors::Dtype::F32,
                    vec![1, 1],
                    &[0, 0, 0, 0],
                )
                .unwrap(),
            )],
            &None,
        )
        .unwrap();
        assert!(GloveSubset::from_safetensors(&other).is_err());
        let dir = tempfile::tempdir().unwrap();
        assert!(GloveSubset::load(&dir.path().join("missing.safetensors")).is_err());
    }

    #[test]
    fn parts_are_checked() {
        assert!(GloveSubset::new(2, vec!["a".into()], vec![1.0]).is_err());
        assert!(GloveSubset::new(1, vec!["a".into(), "a".into()], vec![1.0, 2.0]).is_err());
        assert!(GloveSubset::new(0, vec![], vec![]).is_err());
    }

    #[test]
    fn embedding_gives_zeros_for_missing_words_and_padding() {
        let s = GloveSubset::new(
            2,
            vec!["car".into(), "Park".into()],
            vec![1.0, 2.0, 3.0, 4.0],
        )
        .unwrap();
        let t = tokenize("Park the car.", 5);
        let e = s.embed(&t);
        assert_eq!(e.len(), 5 * 2);
        assert_eq!(e, [3.0, 4.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(s.vector_or_zeros("nothing"), [0.0, 0.0]);
    }
}
