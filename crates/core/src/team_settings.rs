//! The project settings for running a team (docs/workflow.md, "Gold samples, traps and
//! assignments"): how often annotators are served gold samples, the quality thresholds
//! below which a person is flagged, and whether queues hide work given to nobody.

use serde::{Deserialize, Serialize};

/// Whole percentages, so the settings stay comparable (`Eq`) and read as people write them.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct TeamSettings {
    /// The share of the samples served to an annotator that are gold, in percent (0: none).
    pub gold_rate_percent: u32,
    /// An annotator whose mean gold IoU is below this (percent) is flagged.
    pub min_gold_iou_percent: u32,
    /// An annotator who hits (centroid inside the gold region) fewer gold samples than
    /// this share (percent) is flagged.
    pub min_gold_hit_percent: u32,
    /// A reviewer who catches fewer traps than this share (percent) is flagged.
    pub min_trap_catch_percent: u32,
    /// A reviewer who sends back more gold revisions than this share (percent) is flagged.
    pub max_false_alarm_percent: u32,
    /// Queues show only the person's own assignments, not the work given to nobody.
    pub hide_unassigned: bool,
}

impl Default for TeamSettings {
    fn default() -> Self {
        TeamSettings {
            gold_rate_percent: 5,
            min_gold_iou_percent: 80,
            min_gold_hit_percent: 90,
            min_trap_catch_percent: 70,
            max_false_alarm_percent: 20,
            hide_unassigned: false,
        }
    }
}

impl TeamSettings {
    pub fn is_default(&self) -> bool {
        *self == TeamSettings::default()
    }

    pub fn check(&self) -> Result<(), String> {
        let pct = [
            ("gold rate", self.gold_rate_percent),
            ("minimum gold IoU", self.min_gold_iou_percent),
            ("minimum gold hit share", self.min_gold_hit_percent),
            ("minimum trap catch rate", self.min_trap_catch_percent),
            ("maximum false-alarm rate", self.max_false_alarm_percent),
        ];
        match pct.iter().find(|(_, v)| *v > 100) {
            Some((what, v)) => Err(format!("settings: {what} {v} %; at most 100")),
            None if self.gold_rate_percent == 100 => {
                Err("settings: a gold rate of 100 % would serve nothing but gold".into())
            }
            None => Ok(()),
        }
    }
}
