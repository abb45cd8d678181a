//! Command-length buckets used in the paper's ablation (words split on whitespace).

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum LengthBucket {
    /// T < 10 words.
    #[serde(rename = "lt10")]
    Short,
    /// 10 <= T < 20 words.
    #[serde(rename = "10to20")]
    Medium,
    /// T >= 20 words.
    #[serde(rename = "ge20")]
    Long,
}

impl LengthBucket {
    pub const ALL: [LengthBucket; 3] = [
        LengthBucket::Short,
        LengthBucket::Medium,
        LengthBucket::Long,
    ];

    pub fn of(command: &str) -> LengthBucket {
        match command.split_whitespace().count() {
            0..=9 => LengthBucket::Short,
            10..=19 => LengthBucket::Medium,
            _ => LengthBucket::Long,
        }
    }

    pub fn label(&self) -> &'static str {
        match self {
            LengthBucket::Short => "T < 10",
            LengthBucket::Medium => "10 <= T < 20",
            LengthBucket::Long => "T >= 20",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bucket_edges() {
        assert_eq!(LengthBucket::of(""), LengthBucket::Short);
        assert_eq!(
            LengthBucket::of("one two three four five six seven eight nine"),
            LengthBucket::Short
        );
        assert_eq!(LengthBucket::of(&"w ".repeat(10)), LengthBucket::Medium);
        assert_eq!(LengthBucket::of(&"w ".repeat(19)), LengthBucket::Medium);
        assert_eq!(LengthBucket::of(&"w\t".repeat(20)), LengthBucket::Long);
    }
}
