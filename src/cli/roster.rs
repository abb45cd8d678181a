//! `regseg roster`: list the roster, or (as a maintainer) set or remove a member's roles.

use std::path::PathBuf;

use anyhow::bail;

use regseg_core::project::{Project, Role};
use regseg_workflow::Workflow;

use super::workflow_common::{open_for_writing, print_event};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// The maintainer making a change.
    #[arg(long)]
    pub user: Option<String>,
    /// Member to add or change.
    #[arg(long, requires = "roles")]
    pub set: Option<String>,
    /// Their roles: comma-separated annotator, reviewer, maintainer.
    #[arg(long, value_delimiter = ',', value_parser = parse_role)]
    pub roles: Vec<Role>,
    /// Member to remove.
    #[arg(long, conflicts_with = "set")]
    pub remove: Option<String>,
    #[arg(long)]
    pub json: bool,
}

fn parse_role(s: &str) -> Result<Role, String> {
    match s.trim() {
        "annotator" => Ok(Role::Annotator),
        "reviewer" => Ok(Role::Reviewer),
        "maintainer" => Ok(Role::Maintainer),
        other => Err(format!(
            "unknown role {other:?}; one of annotator, reviewer, maintainer"
        )),
    }
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let change = match (&a.set, &a.remove) {
        (Some(name), _) => Some((name.clone(), a.roles.clone())),
        (None, Some(name)) => Some((name.clone(), Vec::new())),
        (None, None) => None,
    };
    if let Some((member, roles)) = change {
        let Some(user) = &a.user else {
            bail!("changing the roster needs --user (a maintainer)");
        };
        let (_p, mut wf) = open_for_writing(&a.project, user)?;
        let e = wf.set_roster(&member, roles)?;
        return print_event(&e, a.json);
    }
    let project = Project::open(&a.project)?;
    let wf = Workflow::open(&project, None)?;
    let roster = &wf.state().roster;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(roster)?)?;
    } else {
        for (name, roles) in roster {
            let roles: Vec<&str> = roles
                .iter()
                .map(|r| match r {
                    Role::Annotator => "annotator",
                    Role::Reviewer => "reviewer",
                    Role::Maintainer => "maintainer",
                })
                .collect();
            outln!("{name:<20} {}", roles.join(", "))?;
        }
        let s = &wf.state().settings;
        outln!("panel size {}, quorum {}", s.panel_size, s.quorum)?;
    }
    Ok(())
}
