//! Progress counts: by state, split and category, and their cross-tabulation.

use std::collections::BTreeMap;

use serde::Serialize;

use regseg_core::category::Category;
use regseg_core::sample::Sample;
use regseg_core::sample_state::SampleState;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StatusCounts {
    pub samples: usize,
    pub by_state: BTreeMap<&'static str, usize>,
    pub by_split: BTreeMap<&'static str, usize>,
    pub by_category: BTreeMap<&'static str, usize>,
    /// split -> state -> count.
    pub by_split_and_state: BTreeMap<&'static str, BTreeMap<&'static str, usize>>,
}

/// Counts samples given each one's state and category (same order as `samples`).
pub fn count(samples: &[Sample], states: &[SampleState], categories: &[Category]) -> StatusCounts {
    let mut c = StatusCounts {
        samples: samples.len(),
        ..Default::default()
    };
    // Every state and category appears, zero or not, so scripts can rely on the keys.
    for s in SampleState::ALL {
        c.by_state.insert(s.id(), 0);
    }
    for k in Category::ALL {
        c.by_category.insert(k.id(), 0);
    }
    for ((sample, state), cat) in samples.iter().zip(states).zip(categories) {
        *c.by_state.entry(state.id()).or_default() += 1;
        *c.by_split.entry(sample.split.as_str()).or_default() += 1;
        *c.by_category.entry(cat.id()).or_default() += 1;
        *c.by_split_and_state
            .entry(sample.split.as_str())
            .or_default()
            .entry(state.id())
            .or_default() += 1;
    }
    c
}

/// The counts of a project as its workflow stands: each sample's folded state and its
/// category (a person's override, else the suggestion). What `regseg status` and the
/// dashboard both show.
pub fn of_workflow(samples: &[Sample], wf: &crate::Workflow) -> StatusCounts {
    let states: Vec<_> = samples
        .iter()
        .map(|s| wf.true_state().state_of(&s.token))
        .collect();
    let categories: Vec<_> = samples
        .iter()
        .map(|s| wf.category_of(&s.token).unwrap_or(s.suggested_category))
        .collect();
    count(samples, &states, &categories)
}

impl StatusCounts {
    pub fn to_text(&self) -> String {
        let mut s = format!("{} samples\n", self.samples);
        let table = |title: &str, m: &BTreeMap<&'static str, usize>| {
            let mut t = format!("{title}:\n");
            for (k, n) in m {
                t.push_str(&format!("  {k:<16} {n:>7}\n"));
            }
            t
        };
        s += &table("By state", &self.by_state);
        s += &table("By split", &self.by_split);
        s += &table("By category", &self.by_category);
        s
    }
}
