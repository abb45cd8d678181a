//! The maintainer's team actions on a [`Workflow`]: marking gold samples, making review
//! traps, assigning samples. Each writes its events through the one write path (rules,
//! signature, chain) like every other action.

use regseg_core::degrade::{self, Degrade};
use regseg_core::project::Role;

use super::assign::{MAX_SAMPLES_PER_EVENT, Task};
use super::error::WorkflowError;
use super::event::{Event, EventKind};
use super::store::Workflow;

impl Workflow {
    /// Marks an accepted sample as gold: its accepted revision's mask is the reference.
    pub fn mark_gold(&mut self, sample: &str) -> Result<Event, WorkflowError> {
        self.refresh()?;
        let mask = self
            .true_state()
            .sample(sample)
            .and_then(|f| f.latest())
            .map(|r| r.mask.clone())
            .unwrap_or_default();
        self.write(EventKind::Gold {
            sample: sample.into(),
            mask: Some(mask),
        })
    }

    /// Unmarks a gold sample: its attempts and traps stop counting.
    pub fn unmark_gold(&mut self, sample: &str) -> Result<Event, WorkflowError> {
        self.write(EventKind::Gold {
            sample: sample.into(),
            mask: None,
        })
    }

    /// Makes a review trap on a gold sample: its gold mask degraded by `kinds` in order,
    /// stored, and a `trap` event naming it (`name`, or `trap-N` for its N-th trap).
    pub fn make_trap(
        &mut self,
        sample: &str,
        name: Option<&str>,
        kinds: &[Degrade],
    ) -> Result<Event, WorkflowError> {
        self.refresh()?;
        let gold = self
            .true_state()
            .sample(sample)
            .and_then(super::gold::active)
            .cloned()
            .ok_or_else(|| WorkflowError::BadValue {
                field: "gold",
                why: format!("{sample} is not a gold sample; traps are made from gold samples"),
            })?;
        let name = name
            .map(str::to_string)
            .unwrap_or_else(|| format!("trap-{}", gold.traps.len() + 1));
        super::gold::check_trap_name(&name)?;
        if kinds.is_empty() {
            return Err(WorkflowError::BadValue {
                field: "gold",
                why: format!("a trap needs at least one kind ({})", degrade::KINDS),
            });
        }
        let reference = self
            .masks()
            .get(&gold.mask)
            .map_err(|e| WorkflowError::io(self.masks().dir(), e))?;
        let degraded = degrade::apply_all(&reference, kinds);
        // Only a write that can land stores the mask.
        if let Some(why) = self.read_only() {
            return Err(why);
        }
        let user = self.user().unwrap_or_default().to_string();
        if !self.true_state().has_role(&user, Role::Maintainer) {
            return Err(WorkflowError::NotAMaintainer {
                user,
                action: "make review traps",
            });
        }
        let mask = self
            .masks()
            .put(&degraded)
            .map_err(|e| WorkflowError::io(self.masks().dir(), e))?;
        self.write(EventKind::Trap {
            sample: sample.into(),
            name,
            mask,
            kinds: kinds.iter().map(Degrade::name).collect(),
        })
    }

    /// Changes the project's team settings (gold rate, thresholds, hiding unassigned
    /// work) by `change`, keeping the rest of the settings: one `settings` event.
    pub fn set_team_settings(
        &mut self,
        change: impl FnOnce(&mut regseg_core::team_settings::TeamSettings),
    ) -> Result<Event, WorkflowError> {
        self.refresh()?;
        let mut settings = self.true_state().settings.clone();
        change(&mut settings.team);
        self.set_settings(settings)
    }

    /// Gives `samples` to `member` for `task` (or takes them back, `remove`), in events
    /// of at most [`MAX_SAMPLES_PER_EVENT`] samples.
    pub fn assign(
        &mut self,
        samples: &[String],
        member: &str,
        task: Task,
        remove: bool,
    ) -> Result<Vec<Event>, WorkflowError> {
        samples
            .chunks(MAX_SAMPLES_PER_EVENT)
            .map(|chunk| {
                self.write(EventKind::Assign {
                    samples: chunk.to_vec(),
                    member: member.into(),
                    task,
                    remove,
                })
            })
            .collect()
    }
}
