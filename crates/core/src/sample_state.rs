//! Where a sample stands in the annotate-review loop.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleState {
    Unannotated,
    InReview,
    NeedsRework,
    Accepted,
}

impl SampleState {
    pub const ALL: [SampleState; 4] = [
        SampleState::Unannotated,
        SampleState::InReview,
        SampleState::NeedsRework,
        SampleState::Accepted,
    ];

    pub fn id(&self) -> &'static str {
        match self {
            SampleState::Unannotated => "unannotated",
            SampleState::InReview => "in_review",
            SampleState::NeedsRework => "needs_rework",
            SampleState::Accepted => "accepted",
        }
    }
}
