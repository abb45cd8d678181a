//! What prediction needs of a model: (images, commands) to probability maps. The native
//! model implements it here, a TorchScript module in `torchscript`; `predict` opens
//! either.

use tch::{Device, Tensor};

use super::model_file::Model;
use super::preprocess::{self, EncodedCommand};
use super::text_encoder::Words;
use regseg_text::config::Preprocessing;
use regseg_text::vocab::Vocabulary;

/// Anything that maps (images, commands) to probability maps.
pub trait Segmenter: Send {
    fn preprocessing(&self) -> &Preprocessing;
    fn vocabulary(&self) -> &Vocabulary;
    /// The default mask threshold.
    fn threshold(&self) -> f64;
    fn device(&self) -> Device;
    /// Probabilities [B,1,S,S] for images [B,3,S,S] and encoded commands (B of them).
    fn probabilities(&self, images: &Tensor, cmds: &[EncodedCommand]) -> anyhow::Result<Tensor>;
    /// One line saying what this is.
    fn describe(&self) -> String;
}

impl Segmenter for Model {
    fn preprocessing(&self) -> &Preprocessing {
        &self.net.config().preprocessing
    }
    fn vocabulary(&self) -> &Vocabulary {
        &self.vocab
    }
    fn threshold(&self) -> f64 {
        self.net.config().threshold
    }
    fn device(&self) -> Device {
        self.net.device()
    }
    fn probabilities(&self, images: &Tensor, cmds: &[EncodedCommand]) -> anyhow::Result<Tensor> {
        let batch = preprocess::word_batch(cmds, self.vocab.dim(), self.device());
        let images = images.to_device(self.device());
        let words = match (&batch.vectors, &batch.ids) {
            (_, Some(ids)) if self.net.learned_embedding().is_some() => Words::Ids(ids),
            (Some(v), _) => Words::Vectors(v),
            _ => anyhow::bail!("the commands were encoded for another vocabulary"),
        };
        Ok(self.net.probabilities(&images, words, &batch.mask))
    }
    fn describe(&self) -> String {
        let c = self.net.config();
        format!(
            "native {} model ({:?}, {:?}, C={})",
            c.preset, c.arch, c.backbone, c.channels
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_can_move_to_a_worker_thread() {
        fn send<T: Send>() {}
        send::<Model>();
        send::<Box<dyn Segmenter>>();
    }
}
