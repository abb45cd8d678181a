//! The workflow's one-line texts for people: what `regseg verify` would explain, events
//! not counted for their signature, and how much of the history is signed.

use crate::state::Refusal;

use super::Workflow;

impl Workflow {
    /// One line for people about what `regseg verify` would explain: lines not counted,
    /// chain breaks, events the rules refused. `None` when there is nothing to say.
    pub fn integrity_hint(&self) -> Option<String> {
        let mut parts = Vec::new();
        let problems = self.problems().len();
        if problems > 0 {
            parts.push(format!("{problems} log line(s) or file(s) not counted"));
        }
        if !self.chain_breaks.is_empty() {
            parts.push(format!(
                "{} hash-chain break(s) (lines changed, removed or inserted)",
                self.chain_breaks.len()
            ));
        }
        let refused = |r: Refusal| self.state.ignored.iter().filter(|i| i.refusal == r).count();
        if refused(Refusal::Signature) > 0 {
            parts.push(format!(
                "{} event(s) refused: signature missing, wrong or made with another user's key",
                refused(Refusal::Signature)
            ));
        }
        if refused(Refusal::OtherMask) > 0 {
            parts.push(format!(
                "{} vote(s) not counted: they judged another mask than the counted revision's",
                refused(Refusal::OtherMask)
            ));
        }
        if refused(Refusal::Rule) > 0 {
            parts.push(format!(
                "{} event(s) refused by the rules",
                refused(Refusal::Rule)
            ));
        }
        let hint = (!parts.is_empty()).then(|| {
            format!(
                "{}; run `regseg verify` for each with its file and line",
                parts.join(", ")
            )
        });
        // A cache file that was there and not used (tampered, foreign, oversized): said,
        // though nothing is lost (every signature is checked again, the file rewritten).
        let cache = self.checked.refused().map(|why| {
            format!("the verified-signature cache was not used ({why}); every signature was checked again")
        });
        match (hint, cache) {
            (Some(h), Some(c)) => Some(format!("{h}; {c}")),
            (h, c) => h.or(c),
        }
    }

    /// One line for people when events were refused for their signature or for judging
    /// another mask (what the app's status bar says on opening); `None` otherwise.
    pub fn untrusted_hint(&self) -> Option<String> {
        let n = self
            .state
            .ignored
            .iter()
            .filter(|i| i.refusal != Refusal::Rule)
            .count();
        (n > 0).then(|| {
            format!(
                "{n} event(s) not counted: a missing, wrong or foreign signature, or a vote on another mask; run `regseg verify` for each with its file and line"
            )
        })
    }

    /// One line for people about signatures: how much of the history nothing proves
    /// (unsigned lines from before signing), or `None` when every counted line is signed.
    pub fn signing_note(&self) -> Option<String> {
        let s = &self.state.signing;
        if s.unsigned == 0 {
            return None;
        }
        Some(match &s.since {
            None => format!(
                "unsigned project: its {} event(s) carry no signature (written before regseg signed events), so nothing proves who wrote them; signing starts with the next event",
                s.unsigned
            ),
            Some(since) => format!(
                "{} unsigned event(s) from before signing started (at {since}) are unverified; {} signed event(s) verified",
                s.unsigned, s.verified
            ),
        })
    }
}
