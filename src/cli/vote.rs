//! `regseg vote`: accept or send back a revision.

use std::path::PathBuf;

use anyhow::anyhow;

use regseg_workflow::{Pin, Scribble, Verdict};

use super::workflow_common::{open_for_writing, print_event};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// Who votes (a reviewer on the roster).
    #[arg(long)]
    pub user: String,
    #[arg(long)]
    pub sample: String,
    /// The revision voted on (default: the latest).
    #[arg(long)]
    pub revision: Option<u32>,
    #[arg(
        long,
        conflicts_with = "send_back",
        required_unless_present = "send_back"
    )]
    pub accept: bool,
    #[arg(long)]
    pub send_back: bool,
    /// What to fix (required with --send-back).
    #[arg(long, default_value = "")]
    pub comment: String,
    /// A point on the image showing the problem, `X,Y` in pixels; repeatable.
    #[arg(long, value_parser = parse_pin)]
    pub pin: Vec<Pin>,
    /// A freehand line on the image, `X,Y;X,Y;...` in pixels (at least two points);
    /// repeatable.
    #[arg(long, value_parser = parse_scribble)]
    pub scribble: Vec<Scribble>,
    #[arg(long)]
    pub json: bool,
}

fn parse_pin(s: &str) -> Result<Pin, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got {s:?}"))?;
    let n = |v: &str| match v.trim().parse::<f32>() {
        Ok(f) if f.is_finite() => Ok(f),
        Ok(_) => Err(format!("{v:?} is not a finite number")),
        Err(e) => Err(format!("{v:?}: {e}")),
    };
    Ok(Pin { x: n(x)?, y: n(y)? })
}

fn parse_scribble(s: &str) -> Result<Scribble, String> {
    let points = s
        .split(';')
        .filter(|p| !p.trim().is_empty())
        .map(parse_pin)
        .collect::<Result<Scribble, String>>()?;
    if points.len() < 2 {
        return Err(format!(
            "a scribble needs at least two points X,Y;X,Y, got {s:?}"
        ));
    }
    Ok(points)
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let (_project, mut wf) = open_for_writing(&a.project, &a.user)?;
    let revision = match a.revision {
        Some(r) => r,
        None => wf
            .state()
            .sample(&a.sample)
            .and_then(|f| f.latest())
            .map(|r| r.number)
            .ok_or_else(|| anyhow!("sample {} has no revision to vote on", a.sample))?,
    };
    let verdict = if a.accept {
        Verdict::Accept
    } else {
        Verdict::SendBack
    };
    let e = wf.vote_marked(
        &a.sample,
        revision,
        verdict,
        &a.comment,
        a.pin.clone(),
        a.scribble.clone(),
    )?;
    print_event(&e, a.json)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pins_and_scribbles_parse_and_bad_ones_are_refused() {
        assert_eq!(parse_pin("3, 4.5").unwrap(), Pin { x: 3.0, y: 4.5 });
        assert!(parse_pin("nan,1").unwrap_err().contains("finite"));
        assert!(parse_pin("3").unwrap_err().contains("X,Y"));
        let s = parse_scribble("1,2;3,4;5,6;").unwrap();
        assert_eq!(s.len(), 3);
        assert!(parse_scribble("1,2").unwrap_err().contains("two points"));
        assert!(parse_scribble("1,2;x,4").is_err());
    }
}
