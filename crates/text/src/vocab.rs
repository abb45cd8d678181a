//! Words: the tokeniser and the vocabulary a model file carries.
//!
//! A `Vocabulary` is either a table of fixed word vectors (a GloVe subset: `words` and a
//! flat `[V, dim]` f32 table) or the word list of a learned embedding (ids index the
//! model's `text_encoder.embedding.weight`; 0 = `<pad>`, 1 = `<unk>`). It is built from
//! plain Rust data (`HashMap<String, Vec<f32>>` or `(Vec<String>, Vec<f32>)`), so the pure
//! GloVe reader in `core` plugs in without tch types.

use std::collections::{HashMap, HashSet};
use std::io::BufRead;

use super::config::Tokenizer;
use crate::text;

pub const PAD: &str = "<pad>";
pub const UNK: &str = "<unk>";

#[derive(Clone, Debug, PartialEq)]
pub struct Vocabulary {
    words: Vec<String>,
    index: HashMap<String, usize>,
    /// `Some` for a vector table ([V, dim] row-major), `None` for a learned embedding's ids.
    vectors: Option<Vec<f32>>,
    dim: usize,
    /// Row used for words not in the table (`None`: the zero vector). A table exported
    /// from a learned embedding keeps its `<unk>` row here.
    unknown: Option<usize>,
}

impl Vocabulary {
    /// A fixed vector table; `vectors.len()` must be `words.len() * dim`. A repeated word
    /// keeps its first row.
    pub fn vectors(words: Vec<String>, vectors: Vec<f32>, dim: usize) -> Result<Self, String> {
        if vectors.len() != words.len() * dim {
            return Err(format!(
                "{} words need {} vector values ({}-d), got {}",
                words.len(),
                words.len() * dim,
                dim,
                vectors.len()
            ));
        }
        let mut index = HashMap::with_capacity(words.len());
        for (i, w) in words.iter().enumerate() {
            index.entry(w.clone()).or_insert(i);
        }
        Ok(Vocabulary {
            words,
            index,
            vectors: Some(vectors),
            dim,
            unknown: None,
        })
    }

    /// From a map word -> vector (sorted by word, so the table is deterministic).
    pub fn from_map(map: &HashMap<String, Vec<f32>>, dim: usize) -> Result<Self, String> {
        let mut words: Vec<&String> = map.keys().collect();
        words.sort();
        let mut flat = Vec::with_capacity(words.len() * dim);
        for w in &words {
            let v = &map[*w];
            if v.len() != dim {
                return Err(format!("word {w:?} has a {}-d vector, not {dim}", v.len()));
            }
            flat.extend_from_slice(v);
        }
        Vocabulary::vectors(words.into_iter().cloned().collect(), flat, dim)
    }

    /// An empty vector table: every word gets the zero vector.
    pub fn empty(dim: usize) -> Self {
        Vocabulary::vectors(Vec::new(), Vec::new(), dim).expect("empty table")
    }

    /// The word list of a learned embedding: `<pad>`, `<unk>`, then `words` (duplicates and
    /// the two specials dropped, order kept).
    pub fn learned<I: IntoIterator<Item = String>>(words: I, dim: usize) -> Self {
        let mut list = vec![PAD.to_string(), UNK.to_string()];
        let mut seen: HashSet<String> = list.iter().cloned().collect();
        for w in words {
            if !w.is_empty() && seen.insert(w.clone()) {
                list.push(w);
            }
        }
        let index = list
            .iter()
            .enumerate()
            .map(|(i, w)| (w.clone(), i))
            .collect();
        Vocabulary {
            words: list,
            index,
            vectors: None,
            dim,
            unknown: Some(1),
        }
    }

    /// A learned embedding's table turned into fixed vectors (for TorchScript export):
    /// unknown words keep mapping to the `<unk>` row.
    pub fn learned_as_vectors(&self, table: Vec<f32>) -> Result<Self, String> {
        let mut v = Vocabulary::vectors(self.words.clone(), table, self.dim)?;
        v.unknown = self.index.get(UNK).copied();
        Ok(v)
    }

    pub fn with_unknown_row(mut self, row: Option<usize>) -> Result<Self, String> {
        if let Some(r) = row
            && r >= self.words.len()
        {
            return Err(format!(
                "unknown row {r} outside {} words",
                self.words.len()
            ));
        }
        self.unknown = row;
        Ok(self)
    }

    pub fn len(&self) -> usize {
        self.words.len()
    }

    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    pub fn words(&self) -> &[String] {
        &self.words
    }

    /// The flat vector table, for a vector vocabulary.
    pub fn table(&self) -> Option<&[f32]> {
        self.vectors.as_deref()
    }

    pub fn is_learned(&self) -> bool {
        self.vectors.is_none()
    }

    pub fn unknown_row(&self) -> Option<usize> {
        self.unknown
    }

    pub fn contains(&self, word: &str) -> bool {
        self.index.contains_key(word)
    }

    /// The vector of a word (vector vocabularies): its row, else the unknown row, else
    /// `None` (the zero vector).
    pub fn vector(&self, word: &str) -> Option<&[f32]> {
        let table = self.vectors.as_ref()?;
        let row = self.index.get(word).copied().or(self.unknown)?;
        Some(&table[row * self.dim..(row + 1) * self.dim])
    }

    /// The id of a word (learned vocabularies): its index, else `<unk>` (1).
    pub fn id(&self, word: &str) -> i64 {
        self.index.get(word).copied().or(self.unknown).unwrap_or(1) as i64
    }

    /// Reads the GloVe text format (`word v1 ... vdim` a line, split on ASCII space, the
    /// last `dim` fields are the vector and the rest, joined by spaces, the word), keeping
    /// only the words in `keep` when given. Errors name the line.
    pub fn read_glove_text<R: BufRead>(
        reader: R,
        dim: usize,
        keep: Option<&HashSet<String>>,
    ) -> Result<Self, String> {
        let mut words = Vec::new();
        let mut flat = Vec::new();
        let mut seen = HashSet::new();
        for (i, line) in reader.split(b'\n').enumerate() {
            let line = line.map_err(|e| format!("line {}: {e}", i + 1))?;
            let line = String::from_utf8_lossy(&line);
            let line = line.trim_end_matches(['\r', '\n']);
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(' ').collect();
            if fields.len() < dim + 1 {
                return Err(format!(
                    "line {}: {} fields, expected a word and {dim} numbers",
                    i + 1,
                    fields.len()
                ));
            }
            let word = fields[..fields.len() - dim].join(" ");
            if keep.is_some_and(|k| !k.contains(&word)) || !seen.insert(word.clone()) {
                continue;
            }
            for f in &fields[fields.len() - dim..] {
                flat.push(
                    f.parse::<f32>()
                        .map_err(|_| format!("line {}: {f:?} is not a number", i + 1))?,
                );
            }
            words.push(word);
        }
        Vocabulary::vectors(words, flat, dim)
    }
}

/// Splits a command into tokens with the model's rule set (`core::text`, the one
/// tokeniser). Case is kept unless `lowercase`.
pub fn tokenize(text: &str, tokenizer: Tokenizer, lowercase: bool) -> Vec<String> {
    text::split(text, tokenizer.rules(), lowercase)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokenizer_splits_outer_punctuation_and_keeps_case() {
        let t = tokenize(
            "Park (behind) the red car, don't stop!  ...",
            Tokenizer::WordsPunct,
            false,
        );
        assert_eq!(
            t,
            [
                "Park", "(", "behind", ")", "the", "red", "car", ",", "don't", "stop", "!", ".",
                ".", "."
            ]
        );
        assert_eq!(
            tokenize("Turn LEFT.", Tokenizer::Whitespace, true),
            ["turn", "left."]
        );
        assert_eq!(
            tokenize(
                "Park (behind) the car, don't stop!",
                Tokenizer::Spacy,
                false
            ),
            [
                "Park", "(", "behind", ")", "the", "car", ",", "do", "n't", "stop", "!"
            ]
        );
    }

    #[test]
    fn glove_text_with_spaces_in_words_and_subset() {
        let text = "the 1 2 3\n. 0.5 -1 2e-1\nat&t co 7 8 9\nthe 9 9 9\n";
        let v = Vocabulary::read_glove_text(text.as_bytes(), 3, None).unwrap();
        assert_eq!(v.words(), ["the", ".", "at&t co"]);
        assert_eq!(v.vector("the").unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(v.vector("at&t co").unwrap(), [7.0, 8.0, 9.0]);
        assert_eq!(v.vector("missing"), None);
        let keep: HashSet<String> = [".".to_string()].into();
        let v = Vocabulary::read_glove_text(text.as_bytes(), 3, Some(&keep)).unwrap();
        assert_eq!(v.words(), ["."]);
        let err = Vocabulary::read_glove_text("a 1 x 3\n".as_bytes(), 3, None).unwrap_err();
        assert!(err.contains("line 1"), "{err}");
    }

    #[test]
    fn learned_vocabulary_ids() {
        let v = Vocabulary::learned(
            ["car".into(), "<pad>".into(), "car".into(), "left".into()],
            4,
        );
        assert_eq!(v.words(), ["<pad>", "<unk>", "car", "left"]);
        assert_eq!(v.id("left"), 3);
        assert_eq!(v.id("tree"), 1);
        assert!(v.is_learned());
        let table: Vec<f32> = (0..16).map(|i| i as f32).collect();
        let t = v.learned_as_vectors(table).unwrap();
        assert_eq!(t.vector("tree").unwrap(), [4.0, 5.0, 6.0, 7.0]);
    }

    #[test]
    fn from_map_is_sorted() {
        let map: HashMap<String, Vec<f32>> = [
            ("b".to_string(), vec![1.0, 2.0]),
            ("a".to_string(), vec![3.0, 4.0]),
        ]
        .into();
        let v = Vocabulary::from_map(&map, 2).unwrap();
        assert_eq!(v.words(), ["a", "b"]);
        assert_eq!(v.table().unwrap(), [3.0, 4.0, 1.0, 2.0]);
        assert!(Vocabulary::from_map(&map, 3).is_err());
    }
}
