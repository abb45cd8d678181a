//! Action categories and the rules that suggest one from a command's text.
//!
//! The rules are ordered so that a command with several verbs gets the one that decides
//! where the car ends up: "slow down and park behind the car" is Stop/Park, "turn left and
//! follow the van" is Turn. The first rule that matches wins; every rule has a name so a
//! report can say how many samples each one placed.

use std::sync::LazyLock;

use regex::Regex;
use serde::{Deserialize, Serialize};

/// The manoeuvre a command asks for (the paper's action types, plus `Other`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    StopPark,
    Follow,
    Turn,
    MaintainCourse,
    GoSlowFast,
    ChangeLanes,
    Other,
}

impl Category {
    pub const ALL: [Category; 7] = [
        Category::StopPark,
        Category::Follow,
        Category::Turn,
        Category::MaintainCourse,
        Category::GoSlowFast,
        Category::ChangeLanes,
        Category::Other,
    ];

    /// The id used in files and on the command line.
    pub fn id(&self) -> &'static str {
        match self {
            Category::StopPark => "stop_park",
            Category::Follow => "follow",
            Category::Turn => "turn",
            Category::MaintainCourse => "maintain_course",
            Category::GoSlowFast => "go_slow_fast",
            Category::ChangeLanes => "change_lanes",
            Category::Other => "other",
        }
    }

    /// The label shown to people (as in the paper's tables).
    pub fn label(&self) -> &'static str {
        match self {
            Category::StopPark => "Stop/Park",
            Category::Follow => "Follow",
            Category::Turn => "Turn",
            Category::MaintainCourse => "Maintain Course",
            Category::GoSlowFast => "Go Slow/Fast",
            Category::ChangeLanes => "Change lanes",
            Category::Other => "Other",
        }
    }

    pub fn parse(id: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.id() == id)
    }
}

impl std::fmt::Display for Category {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

/// A suggestion and the rule that produced it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Suggestion {
    pub category: Category,
    /// The name of the rule that matched, or `"fallback"` for `Other`.
    pub rule: &'static str,
}

struct Rule {
    name: &'static str,
    category: Category,
    pattern: Regex,
}

/// The rules in priority order. Patterns run on the normalised text (lower case, words
/// separated by single spaces, punctuation removed, negated verbs and noun uses of "stop"
/// taken out), with word boundaries.
const RULE_TABLE: &[(&str, Category, &str)] = &[
    // Where the car comes to rest decides the region, whatever it does on the way.
    (
        "park",
        Category::StopPark,
        r"\b(park|parks|parking|pull (over|up|in|into|off|alongside|next|beside|closer|near|to)|pulling (over|up)|drop (me|us|him|her|them)|drop off|dropping|let (me|us|him|her|them) (get )?(out|off|in)|get out|pick (up|him|her|them|me|us|my|that|the|this)|pickup|picking up|halt|stop|stops|stopping|stopped|make a stop|come to a stop|find (me )?a (spot|space|place)|leave me|destination|take me to|bring me to)\b",
    ),
    // A lane change names the lane the car ends in, even when a turn word follows.
    (
        "lane_change",
        Category::ChangeLanes,
        r"\b((change|changing|switch|switching|swap) (the )?(lanes?|to (the )?\w+ lane|into the \w+ lane)|lane change|merge|merging|(move|get|go|pull|shift|switch|change|drive) (over )?(in|into|in to|to|on) (the|a|that|this|same|next|other|left|right|middle) ((\w+ ){0,2})lane|(be|get) in the same lane|other lane)\b",
    ),
    (
        "turn",
        Category::Turn,
        r"\b(turn|turns|turning|u turn|you turn|take (a|the) (\w+ )?(left|right|roundabout)|make (a|the) (\w+ )?(left|right)|hang a (left|right)|go (to the )?(left|right)|head (left|right))\b",
    ),
    (
        "follow",
        Category::Follow,
        r"\b(follow|follows|following|tail|go after|keep up with|(stay|keep|go|move|drive|get|pull forward) behind|stay with|same (direction|road|street) as|go where)\b",
    ),
    (
        "speed",
        Category::GoSlowFast,
        r"\b(slow|slower|slowly|speed up|speed|spead|faster|accelerate|decelerate|hurry|brake|overtake|overtaking|pass|passing|go past|drive past|get past|catch up|get (a bit )?closer|move closer|close (in|the gap)|approach|(reduce|decrease) (the )?distance|creep|pull forward|(keep|maintain) (a )?(safe )?distance|yield|let (the|that|this|a) (\w+ ){0,3}(cross|pass|pull|enter|go))\b",
    ),
    (
        "keep_going",
        Category::MaintainCourse,
        r"\b(continue|continuing|keep going|keep driving|keep straight|go straight|straight ahead|drive straight|go forward|move forward|drive on|carry on|proceed|stay in (the |this |our |your )?(same |\w+ )?lane|stay in lane|keep (to|in) (this|the|our) lane|keep in line|go ahead|drive ahead|keep moving|go on|(stay|keep) (to )?(the |your )?(left|right)|drive around|go around|get around|pull around|avoid|evade|stay clear|steer)\b",
    ),
    // Waiting is a stop, and caution a slow-down, but only when nothing else was named.
    (
        "wait",
        Category::StopPark,
        r"\b(wait|waiting|pause|hold on|hold up)\b",
    ),
    (
        "caution",
        Category::GoSlowFast,
        r"\b(careful|carefully|watch out|look out)\b",
    ),
];

static RULES: LazyLock<Vec<Rule>> = LazyLock::new(|| {
    RULE_TABLE
        .iter()
        .map(|&(name, category, pattern)| Rule {
            name,
            category,
            pattern: Regex::new(pattern).expect("category rule patterns are valid"),
        })
        .collect()
});

static NON_WORD: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"[^a-z0-9']+").expect("valid pattern"));
/// "do not turn", "don't stop": the negated verb says what not to do.
static NEGATED: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"\b(do not|don't|dont|never|not) \w+").expect("valid pattern"));
/// "stop" as a noun does not ask the car to stop.
static STOP_NOUN: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"\b(next|bus|its|it's|it is|their|the) (stop|stops)\b|\bstop (sign|light|lights|signs)\b",
    )
    .expect("valid pattern")
});

fn normalise(command: &str) -> String {
    let lower = command.to_lowercase().replace(['-', '’'], " ");
    let words = NON_WORD.replace_all(&lower, " ");
    let words = words.split_whitespace().collect::<Vec<_>>().join(" ");
    let words = NEGATED.replace_all(&words, " ");
    STOP_NOUN.replace_all(&words, " ").into_owned()
}

/// Suggests the category of a command; deterministic, the first matching rule wins.
pub fn suggest(command: &str) -> Suggestion {
    let text = normalise(command);
    RULES
        .iter()
        .find(|rule| rule.pattern.is_match(&text))
        .map(|rule| Suggestion {
            category: rule.category,
            rule: rule.name,
        })
        .unwrap_or(Suggestion {
            category: Category::Other,
            rule: "fallback",
        })
}

/// The names of all rules in priority order, then `"fallback"`.
pub fn rule_names() -> Vec<&'static str> {
    RULE_TABLE
        .iter()
        .map(|&(name, _, _)| name)
        .chain(std::iter::once("fallback"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cat(s: &str) -> Category {
        suggest(s).category
    }

    #[test]
    fn spec_examples() {
        use Category::*;
        assert_eq!(cat("park next to the white van"), StopPark);
        assert_eq!(cat("pull over by the bin"), StopPark);
        assert_eq!(cat("stop behind the truck"), StopPark);
        assert_eq!(cat("follow the yellow car in the left lane"), Follow);
        assert_eq!(cat("turn left at the intersection"), Turn);
        assert_eq!(cat("take the next right after the bus"), Turn);
        assert_eq!(cat("continue straight"), MaintainCourse);
        assert_eq!(cat("keep going in this lane"), MaintainCourse);
        assert_eq!(cat("slow down behind the cyclist"), GoSlowFast);
        assert_eq!(cat("speed up and pass the van"), GoSlowFast);
        assert_eq!(cat("switch to the middle lane"), ChangeLanes);
        assert_eq!(cat("get into the next lane behind the car"), ChangeLanes);
        assert_eq!(cat("what a lovely day"), Other);
    }

    #[test]
    fn the_deciding_verb_wins() {
        use Category::*;
        assert_eq!(cat("slow down and park behind the car"), StopPark);
        assert_eq!(
            cat("i know that white car, please turn left and follow the vehicle"),
            Turn
        );
        assert_eq!(cat("keep following the car in front of us."), Follow);
        assert_eq!(
            cat("change lanes so that we are behind the red caravan."),
            ChangeLanes
        );
        assert_eq!(
            cat("Slow down and stop next to this man on the left."),
            StopPark
        );
    }

    #[test]
    fn negations_and_noun_stops_are_not_verbs() {
        use Category::*;
        assert_eq!(cat("follow this bus to it is next stop"), Follow);
        assert_eq!(
            cat("do not turn. there is a pedestrian crossing, continue"),
            MaintainCourse
        );
        assert_eq!(cat("Don't stop, keep going"), MaintainCourse);
        assert_eq!(
            cat("the police officer is telling us to stop. stop next to him."),
            StopPark
        );
        assert_eq!(cat("make a stop here near mike"), StopPark);
        assert_eq!(cat("stay in the left lane"), MaintainCourse);
        // "parked" describes the van; it does not ask the car to park.
        assert_eq!(
            cat("continue straight past the green van parked on the left"),
            MaintainCourse
        );
    }

    #[test]
    fn every_category_has_an_id_and_label_that_round_trip() {
        for c in Category::ALL {
            assert_eq!(Category::parse(c.id()), Some(c));
            assert!(!c.label().is_empty());
        }
        assert_eq!(rule_names().last(), Some(&"fallback"));
    }
}
