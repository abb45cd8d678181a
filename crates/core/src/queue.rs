//! The work queue: which samples a person sees, in what order, under their filters.

use super::category::Category;
use super::sample::{Sample, Split};
use super::sample_state::SampleState;

/// Which states the queue shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum StateFilter {
    #[default]
    All,
    /// What an annotator still has to do: unannotated and needs-rework samples.
    ToDo,
    Only(SampleState),
}

impl StateFilter {
    pub fn label(&self) -> &'static str {
        match self {
            StateFilter::All => "all states",
            StateFilter::ToDo => "to do",
            StateFilter::Only(s) => s.id(),
        }
    }

    fn admits(&self, state: SampleState) -> bool {
        match self {
            StateFilter::All => true,
            StateFilter::ToDo => {
                matches!(state, SampleState::Unannotated | SampleState::NeedsRework)
            }
            StateFilter::Only(s) => *s == state,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct QueueFilter {
    pub state: StateFilter,
    pub split: Option<Split>,
    pub category: Option<Category>,
    /// Case-insensitive text in the command or the token.
    pub text: String,
}

/// What the queue needs to know about each sample besides the sample itself.
pub struct SampleFacts {
    pub state: SampleState,
    pub category: Category,
    /// The sample needs rework and the person looking wrote the revision sent back.
    pub own_rework: bool,
}

/// Indices into `samples` that pass the filter: the viewer's own rework first, then the
/// rest in project order.
pub fn build(
    samples: &[Sample],
    facts: impl Fn(&Sample) -> SampleFacts,
    filter: &QueueFilter,
) -> Vec<usize> {
    let needle = filter.text.trim().to_lowercase();
    let mut own = Vec::new();
    let mut rest = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let f = facts(s);
        let pass = filter.state.admits(f.state)
            && filter.split.is_none_or(|sp| sp == s.split)
            && filter.category.is_none_or(|c| c == f.category)
            && (needle.is_empty()
                || s.command.to_lowercase().contains(&needle)
                || s.token.contains(&needle));
        if pass {
            if f.own_rework {
                own.push(i)
            } else {
                rest.push(i)
            }
        }
    }
    own.extend(rest);
    own
}

/// The queue position after (or before, `forward = false`) the selected sample; the first
/// entry when the selection is not in the queue.
pub fn step(queue: &[usize], selected: usize, forward: bool) -> Option<usize> {
    let Some(pos) = queue.iter().position(|&i| i == selected) else {
        return queue.first().copied();
    };
    if forward {
        queue.get(pos + 1).copied()
    } else {
        pos.checked_sub(1).map(|p| queue[p])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(token: &str, command: &str, split: Split) -> Sample {
        Sample {
            suggested_category: Category::StopPark,
            ..Sample::new(token, split, "x.jpg", command)
        }
    }

    fn samples() -> Vec<Sample> {
        vec![
            sample("a", "Park behind the van", Split::Train),
            sample("b", "follow the bus", Split::Val),
            sample("c", "park near the bin", Split::Val),
            sample("d", "turn left", Split::Val),
        ]
    }

    fn facts(s: &Sample) -> SampleFacts {
        let state = match s.token.as_str() {
            "a" => SampleState::Accepted,
            "b" => SampleState::NeedsRework,
            "c" => SampleState::Unannotated,
            _ => SampleState::NeedsRework,
        };
        SampleFacts {
            state,
            category: if s.token == "b" {
                Category::Follow
            } else {
                Category::StopPark
            },
            own_rework: s.token == "d",
        }
    }

    #[test]
    fn own_rework_comes_first_and_filters_combine() {
        let s = samples();
        assert_eq!(build(&s, facts, &QueueFilter::default()), vec![3, 0, 1, 2]);
        let todo = QueueFilter {
            state: StateFilter::ToDo,
            ..Default::default()
        };
        assert_eq!(build(&s, facts, &todo), vec![3, 1, 2]);
        let text = QueueFilter {
            text: " PARK ".into(),
            ..Default::default()
        };
        assert_eq!(build(&s, facts, &text), vec![0, 2]);
        let narrow = QueueFilter {
            state: StateFilter::Only(SampleState::NeedsRework),
            split: Some(Split::Val),
            category: Some(Category::Follow),
            text: String::new(),
        };
        assert_eq!(build(&s, facts, &narrow), vec![1]);
    }

    #[test]
    fn stepping_moves_within_the_queue() {
        let q = [3, 0, 2];
        assert_eq!(step(&q, 3, true), Some(0));
        assert_eq!(step(&q, 2, true), None);
        assert_eq!(step(&q, 0, false), Some(3));
        assert_eq!(step(&q, 3, false), None);
        assert_eq!(
            step(&q, 1, true),
            Some(3),
            "a selection outside the queue jumps to its start"
        );
        assert_eq!(step(&[], 1, true), None);
    }
}
