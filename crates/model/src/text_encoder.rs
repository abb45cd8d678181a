//! `text_encoder.lstm`: one-layer unidirectional LSTM word_dim -> C, batch-first, run over
//! all T positions (padding included; padding comes last, so it never changes the features
//! of real words). With a learned embedding, `text_encoder.embedding.weight` turns token
//! ids into word vectors first.

use tch::nn::Init;
use tch::{Kind, Tensor};

use super::layers::Params;

/// The word input of a batch.
#[derive(Clone, Copy, Debug)]
pub enum Words<'a> {
    /// Word vectors [B,T,word_dim] f32 (GloVe, or rows of a learned table).
    Vectors(&'a Tensor),
    /// Token ids [B,T] i64 into the learned embedding (0 = `<pad>`, 1 = `<unk>`).
    Ids(&'a Tensor),
}

#[derive(Debug)]
pub struct TextEncoder {
    embedding: Option<Tensor>,
    /// weight_ih, weight_hh, bias_ih, bias_hh.
    weights: [Tensor; 4],
    hidden: i64,
}

impl TextEncoder {
    pub fn new(p: &Params, word_dim: i64, hidden: i64, vocab_size: Option<i64>) -> TextEncoder {
        let p = p.sub("text_encoder");
        let embedding = vocab_size.map(|v| {
            p.sub("embedding").param(
                "weight",
                &[v, word_dim],
                Init::Randn {
                    mean: 0.0,
                    stdev: 1.0,
                },
                0.0,
            )
        });
        let l = p.sub("lstm");
        // PyTorch: every LSTM weight uniform in +-1/sqrt(hidden).
        let b = 1.0 / (hidden as f64).sqrt();
        let u = Init::Uniform { lo: -b, up: b };
        let g = 4 * hidden;
        let weights = [
            l.param("weight_ih_l0", &[g, word_dim], u, 0.0),
            l.param("weight_hh_l0", &[g, hidden], u, 0.0),
            l.param("bias_ih_l0", &[g], u, 0.0),
            l.param("bias_hh_l0", &[g], u, 0.0),
        ];
        TextEncoder {
            embedding,
            weights,
            hidden,
        }
    }

    /// The learned table, if any ([vocab_size, word_dim]).
    pub fn embedding(&self) -> Option<&Tensor> {
        self.embedding.as_ref()
    }

    /// Word vectors for the input (looks ids up in the learned table).
    pub fn vectors(&self, words: Words) -> Result<Tensor, String> {
        match words {
            Words::Vectors(v) => Ok(v.shallow_clone()),
            Words::Ids(ids) => match &self.embedding {
                Some(table) => Ok(Tensor::embedding(table, ids, -1, false, false)),
                None => Err("token ids given to a model without a learned embedding".into()),
            },
        }
    }

    /// Word features [B,T,C] for word vectors [B,T,word_dim].
    pub fn forward(&self, vectors: &Tensor) -> Tensor {
        let b = vectors.size()[0];
        let zeros = Tensor::zeros([1, b, self.hidden], (Kind::Float, vectors.device()));
        let w: Vec<&Tensor> = self.weights.iter().collect();
        let (out, _, _) = vectors.lstm(&[&zeros, &zeros], &w, true, 1, 0.0, false, false, true);
        out
    }
}
