//! The scripted demo team behind the embedded sample project: two annotators, three
//! reviewers and a maintainer work on a project through the workflow API alone, so the
//! sample's history is what the real write path produces (hash chains, Lamport clocks,
//! every rule checked), not hand-written files.
//!
//! Each sample gets a plan, a list of review rounds, from a fixed 20-slot pattern: about
//! 30 % unannotated, 20 % in review, 15 % needing rework and 35 % accepted. The samples are
//! shuffled from the seed first, so the states spread over the queue. Annotators submit masks
//! derived from the ground-truth region, either good (within a pixel of it) or flawed
//! (spilling over one edge, too tight, shifted sideways, stopping short), and reviewers say
//! what they see: a send-back names the flaw and pins it on the image.

use std::collections::{BTreeMap, HashMap};

use anyhow::Context;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role};
use regseg_core::sample_state::SampleState;
use regseg_workflow::{Pin, Source, Verdict, Workflow};

use regseg_core::rng::Rng;

/// The project's first roster member: the demo project is created with only them on it.
pub const MAINTAINER: &str = "max";
pub const ANNOTATORS: [&str; 2] = ["ana", "ben"];
pub const REVIEWERS: [&str; 3] = ["rev-kim", "rev-lee", "rev-mo"];

/// The team's draws come from their own stream, apart from the scenes' (0 and 1).
const TEAM_STREAM: u64 = 0x7EA4;

/// What a sample really is: its ground-truth region and the category its command was
/// written for.
pub struct Truth {
    pub region: Mask,
    pub category: Category,
}

/// What the team left behind.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TeamSummary {
    pub events: usize,
    pub states: BTreeMap<SampleState, usize>,
    pub category_overrides: usize,
    pub reopened: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Quality {
    /// Within a pixel of the truth.
    Good,
    /// A flaw at half strength: reviewers may disagree about it.
    Mild,
    Flawed,
}

/// One submitted revision and the verdicts it gets, in voting order.
struct Round {
    mask: Quality,
    votes: &'static [Verdict],
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Plan {
    Untouched,
    OneAccept,
    OneSendBack,
    SplitVotes,
    /// Sent back, reworked, the new revision waiting for votes.
    Resubmitted,
    SentBack,
    /// One lenient accept, then two send-backs.
    SentBackSplit,
    /// Sent back, reworked, sent back again for a different flaw.
    SentBackTwice,
    Accepted,
    /// Accepted over one reviewer's nitpick.
    AcceptedSplit,
    AcceptedSecond,
    /// Accepted, reopened by the maintainer, redone and accepted again.
    Reopened,
}

impl Plan {
    fn rounds(self) -> &'static [Round] {
        use Quality::{Flawed, Good, Mild};
        use Verdict::{Accept as A, SendBack as S};
        match self {
            Plan::Untouched => &[],
            Plan::OneAccept => &[Round {
                mask: Good,
                votes: &[A],
            }],
            Plan::OneSendBack => &[Round {
                mask: Flawed,
                votes: &[S],
            }],
            Plan::SplitVotes => &[Round {
                mask: Mild,
                votes: &[A, S],
            }],
            Plan::Resubmitted => &[
                Round {
                    mask: Flawed,
                    votes: &[S, S],
                },
                Round {
                    mask: Good,
                    votes: &[],
                },
            ],
            Plan::SentBack => &[Round {
                mask: Flawed,
                votes: &[S, S],
            }],
            Plan::SentBackSplit => &[Round {
                mask: Flawed,
                votes: &[A, S, S],
            }],
            Plan::SentBackTwice => &[
                Round {
                    mask: Flawed,
                    votes: &[S, A, S],
                },
                Round {
                    mask: Flawed,
                    votes: &[S, S],
                },
            ],
            Plan::Accepted => &[Round {
                mask: Good,
                votes: &[A, A],
            }],
            Plan::AcceptedSplit => &[Round {
                mask: Good,
                votes: &[A, S, A],
            }],
            Plan::AcceptedSecond => &[
                Round {
                    mask: Flawed,
                    votes: &[S, S],
                },
                Round {
                    mask: Good,
                    votes: &[A, A],
                },
            ],
            Plan::Reopened => &[
                Round {
                    mask: Good,
                    votes: &[A, A],
                },
                Round {
                    mask: Good,
                    votes: &[A, A],
                },
            ],
        }
    }
}

/// One cycle of the mix: 6 unannotated, 4 in review, 3 needing rework, 7 accepted. The
/// first six already cover every state, one- and two-vote reviews and a second round, so
/// even a handful of samples shows them all.
const PATTERN: [Plan; 20] = [
    Plan::Untouched,
    Plan::OneAccept,
    Plan::SentBack,
    Plan::Accepted,
    Plan::SplitVotes,
    Plan::AcceptedSecond,
    Plan::Untouched,
    Plan::Accepted,
    Plan::Resubmitted,
    Plan::SentBackSplit,
    Plan::AcceptedSplit,
    Plan::Untouched,
    Plan::Accepted,
    Plan::OneSendBack,
    Plan::SentBackTwice,
    Plan::AcceptedSecond,
    Plan::Untouched,
    Plan::Accepted,
    Plan::Untouched,
    Plan::Untouched,
];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

impl Side {
    fn word(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
    fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Flaw {
    /// The brush ran over one edge of the region.
    Spill(Side),
    /// The outline stops inside the region all around.
    Tight,
    /// The whole region sits a fraction of a lane to one side.
    Shifted(Side),
    /// The far end is missing.
    Short,
}

impl Flaw {
    /// 0..4, for choosing a flaw and for telling "the same mistake again".
    fn kind(self) -> usize {
        match self {
            Flaw::Spill(_) => 0,
            Flaw::Tight => 1,
            Flaw::Shifted(_) => 2,
            Flaw::Short => 3,
        }
    }
}

/// A sample as the team works it.
struct Work<'a> {
    token: &'a str,
    truth: &'a Truth,
    suggested: Category,
    plan: Plan,
    annotator: usize,
    /// The latest revision's number, mask and flaw (what the reviewers look at).
    revision: u32,
    mask: Option<Mask>,
    flaw: Option<Flaw>,
}

struct Team {
    maintainer: Workflow,
    annotators: Vec<Workflow>,
    reviewers: Vec<Workflow>,
}

impl Team {
    /// Opens every member's log; the maintainer puts the others on the roster.
    fn assemble(project: &Project) -> anyhow::Result<Team> {
        let open = |user: &str| {
            let wf = Workflow::open(project, Some(user))
                .with_context(|| format!("opening the workflow as {user}"))?;
            match wf.read_only() {
                Some(why) => Err(anyhow::Error::new(why)),
                None => Ok(wf),
            }
        };
        let mut maintainer = open(MAINTAINER)?;
        for (names, role) in [
            (&ANNOTATORS[..], Role::Annotator),
            (&REVIEWERS[..], Role::Reviewer),
        ] {
            for name in names {
                maintainer
                    .set_roster(name, vec![role])
                    .with_context(|| format!("{MAINTAINER} adding {name} to the roster"))?;
            }
        }
        Ok(Team {
            maintainer,
            annotators: ANNOTATORS
                .iter()
                .map(|u| open(u))
                .collect::<Result<_, _>>()?,
            reviewers: REVIEWERS
                .iter()
                .map(|u| open(u))
                .collect::<Result<_, _>>()?,
        })
    }
}

/// Runs the team over every sample of `project`, which must have [`MAINTAINER`] on its
/// roster as a maintainer. `truth` holds every sample's truth.
pub fn run(
    project: &Project,
    truth: &HashMap<String, Truth>,
    seed: u64,
) -> anyhow::Result<TeamSummary> {
    let mut rng = Rng::for_stream(seed, 0, TEAM_STREAM);
    let mut team = Team::assemble(project)?;
    let mut order: Vec<_> = project.samples().iter().collect();
    rng.shuffle(&mut order);
    let mut work = Vec::with_capacity(order.len());
    for (sample, &plan) in order.into_iter().zip(PATTERN.iter().cycle()) {
        let truth = truth
            .get(&sample.token)
            .with_context(|| format!("no ground truth for sample {}", sample.token))?;
        // Careless first revisions come more often from one annotator, so the statistics
        // have something to show.
        let careless = plan
            .rounds()
            .first()
            .is_some_and(|r| r.mask != Quality::Good);
        let annotator = usize::from(rng.chance(if careless { 0.7 } else { 0.3 }));
        work.push(Work {
            token: &sample.token,
            truth,
            suggested: sample.suggested_category,
            plan,
            annotator,
            revision: 0,
            mask: None,
            flaw: None,
        });
    }
    // Exactly one reopen: the second plain accept, so a plain one stays.
    if let Some(w) = work.iter_mut().filter(|w| w.plan == Plan::Accepted).nth(1) {
        w.plan = Plan::Reopened;
    }
    let rounds = work
        .iter()
        .map(|w| w.plan.rounds().len())
        .max()
        .unwrap_or(0);
    for round in 0..rounds {
        // The annotators submit this round's revisions, then the reviewers go through
        // their queues, as a team working in batches would.
        for w in work.iter_mut() {
            if let Some(r) = w.plan.rounds().get(round) {
                submit(&mut team, w, r.mask, &mut rng)?;
            }
        }
        for w in &work {
            if let Some(r) = w.plan.rounds().get(round) {
                review(&mut team, w, r.votes, &mut rng)?;
            }
        }
    }
    let wf = &mut team.maintainer;
    wf.refresh()?;
    let mut summary = TeamSummary {
        events: wf.events().len(),
        ..TeamSummary::default()
    };
    for s in project.samples() {
        *summary
            .states
            .entry(wf.state().state_of(&s.token))
            .or_default() += 1;
        if let Some(flow) = wf.state().sample(&s.token) {
            summary.category_overrides += flow.category_changes.len();
            summary.reopened += flow.reopenings.len();
        }
    }
    Ok(summary)
}

fn submit(team: &mut Team, w: &mut Work, quality: Quality, rng: &mut Rng) -> anyhow::Result<()> {
    let who = ANNOTATORS[w.annotator];
    let ctx = |what: &str| format!("{who} {what} sample {}", w.token);
    if w.revision > 0 {
        // Redoing an accepted sample needs the maintainer to reopen it first.
        team.maintainer.refresh()?;
        if team.maintainer.state().state_of(w.token) == SampleState::Accepted {
            let reason = *rng.pick(&[
                "Spot check before export: the far end runs past where the command stops; \
                 please redo it.",
                "Spot check: the edge along the curb is not where the lane ends; please redo it.",
            ]);
            team.maintainer
                .reopen(w.token, reason)
                .with_context(|| format!("{MAINTAINER} reopening sample {}", w.token))?;
        }
    }
    let wf = &mut team.annotators[w.annotator];
    if w.revision == 0 && w.suggested != w.truth.category {
        // The suggestion rules read the words; the annotator knows the manoeuvre.
        wf.set_category(w.token, w.truth.category)
            .with_context(|| ctx("setting the category of"))?;
    }
    let previous = w.flaw;
    let (mask, flaw) = match quality {
        Quality::Good => (jitter(&w.truth.region, rng), None),
        Quality::Mild => flawed(&w.truth.region, 0.5, None, rng),
        // A second flawed revision fixes what was asked and gets something else wrong.
        Quality::Flawed => flawed(&w.truth.region, 1.0, previous, rng),
    };
    let secs = if w.revision == 0 {
        rng.range(70.0, 260.0)
    } else {
        rng.range(30.0, 120.0)
    };
    let secs = (secs * 10.0).round() / 10.0;
    wf.submit(w.token, &mask, w.truth.category, Source::Manual, secs)
        .with_context(|| ctx("submitting"))?;
    w.revision += 1;
    if let Some(fixed) = previous
        && rng.chance(0.6)
    {
        let note = match fixed {
            Flaw::Spill(_) => "Trimmed the part over the edge.",
            Flaw::Tight => "Widened it out to the lane markings.",
            Flaw::Shifted(_) => "Moved it back onto the lane.",
            Flaw::Short => "Extended the far end as asked.",
        };
        wf.comment(w.token, Some(w.revision), note, Vec::new())
            .with_context(|| ctx("commenting on"))?;
    }
    w.mask = Some(mask);
    w.flaw = flaw;
    Ok(())
}

fn review(team: &mut Team, w: &Work, votes: &[Verdict], rng: &mut Rng) -> anyhow::Result<()> {
    let Some(mask) = &w.mask else {
        return Ok(());
    };
    let mut panel: Vec<usize> = (0..REVIEWERS.len()).collect();
    rng.shuffle(&mut panel);
    // Reviewers of one round word the same problem differently: the k-th send-back takes
    // the phrase after the (k-1)-th's.
    let first_phrase = rng.below(PHRASES_PER_FLAW);
    let mut send_backs = 0;
    for (&verdict, &r) in votes.iter().zip(&panel) {
        let (comment, pins) = match verdict {
            Verdict::Accept => (accept_comment(w.flaw, rng).to_string(), Vec::new()),
            Verdict::SendBack => {
                send_backs += 1;
                send_back(
                    &w.truth.region,
                    mask,
                    w.flaw,
                    first_phrase + send_backs,
                    rng,
                )
            }
        };
        team.reviewers[r]
            .vote(w.token, w.revision, verdict, &comment, pins)
            .with_context(|| {
                format!(
                    "{} voting on revision {} of sample {}",
                    REVIEWERS[r], w.revision, w.token
                )
            })?;
    }
    Ok(())
}

fn accept_comment(flaw: Option<Flaw>, rng: &mut Rng) -> &'static str {
    // Most accepts say nothing; a lenient one on a flawed mask says so.
    let phrases: &[&'static str] = match flaw {
        None => &[
            "",
            "",
            "",
            "Looks good.",
            "Clean edges.",
            "Matches the command.",
        ],
        Some(_) => &[
            "",
            "Good enough for me.",
            "Edges could be better; acceptable.",
        ],
    };
    phrases[rng.below(phrases.len())]
}

const PHRASES_PER_FLAW: usize = 3;

/// A send-back's comment, naming the flaw (or a nitpick on a good mask) in the words of
/// `phrase` (taken modulo the phrases there are), and pins on the pixels where the mask and the truth differ.
fn send_back(
    truth: &Mask,
    mask: &Mask,
    flaw: Option<Flaw>,
    phrase: usize,
    rng: &mut Rng,
) -> (String, Vec<Pin>) {
    // A fixed length per list, so every phrase index is in range.
    let say = |p: [&'static str; PHRASES_PER_FLAW]| p[phrase % PHRASES_PER_FLAW];
    let comment = match flaw {
        Some(Flaw::Spill(s)) => say([
            "Spills over the {side} edge; the car cannot go there.",
            "Too wide on the {side}: it runs past where the car can drive.",
            "Goes over the boundary on the {side}; keep it to the drivable part.",
        ])
        .replace("{side}", s.word()),
        Some(Flaw::Shifted(s)) => say([
            "Shifted to the {side}: it should sit where the car would drive.",
            "The whole region is offset to the {side}.",
            "Misplaced: move it back from the {side} onto the lane the command means.",
        ])
        .replace("{side}", s.word()),
        Some(Flaw::Tight) => say([
            "Too tight: paint up to the lane markings on both sides.",
            "The outline stops well inside the drivable area; the car can use the whole lane.",
            "Edges are missing all around.",
        ])
        .to_string(),
        Some(Flaw::Short) => say([
            "Stops short: the car can go further, up to where the command ends.",
            "The far end of the region is missing.",
            "Cut off too early; extend it up the road.",
        ])
        .to_string(),
        None => say([
            "Edge is ragged along the curb; please smooth it.",
            "A few pixels over the line near the bottom; please tidy up.",
            "Outline is a little loose; tighten it before I accept.",
        ])
        .to_string(),
    };
    // Most reviewers pin the problem; some only write.
    let pins = if rng.chance(0.8) {
        pins_on(&xor(truth, mask), rng)
    } else {
        Vec::new()
    };
    (comment, pins)
}

/// A good revision: the truth, or a pixel more or less of it, as a careful hand paints.
fn jitter(truth: &Mask, rng: &mut Rng) -> Mask {
    match rng.below(3) {
        0 => truth.clone(),
        1 => dilate(truth, 1),
        _ => {
            let m = erode(truth, 1);
            if m.count_foreground() > 0 {
                m
            } else {
                truth.clone()
            }
        }
    }
}

/// A flawed revision of `strength` (1 full, 0.5 mild), not repeating `not`'s kind. Tries the
/// other flaws when one cannot show on this region (a tight one on a thin region would
/// erase it); a region no flaw can change is submitted as it is, without a flaw.
fn flawed(truth: &Mask, strength: f64, not: Option<Flaw>, rng: &mut Rng) -> (Mask, Option<Flaw>) {
    const KINDS: usize = 4;
    let first = rng.below(KINDS);
    let w = truth.width() as f64;
    let px = |frac: f64| ((w * frac * strength).round() as u32).max(1);
    for k in 0..KINDS {
        let kind = (first + k) % KINDS;
        if not.map(Flaw::kind) == Some(kind) {
            continue;
        }
        let side = if rng.chance(0.5) {
            Side::Left
        } else {
            Side::Right
        };
        let (m, flaw) = match kind {
            0 => {
                let (m, side) = spill(truth, px(1.0 / 60.0), side);
                (m, Flaw::Spill(side))
            }
            1 => (erode(truth, px(1.0 / 160.0)), Flaw::Tight),
            2 => (shift(truth, px(1.0 / 32.0), side), Flaw::Shifted(side)),
            _ => (cut_far(truth, 0.4 * strength), Flaw::Short),
        };
        if m.count_foreground() > 0 && m.as_bytes() != truth.as_bytes() {
            return (m, Some(flaw));
        }
    }
    (truth.clone(), None)
}

/// `out[x] = 1` where any of `line[x - r ..= x + r]` is 1.
fn spread_line(line: &[u8], out: &mut [u8], r: usize) {
    let mut prefix = Vec::with_capacity(line.len() + 1);
    prefix.push(0u32);
    for &b in line {
        prefix.push(prefix[prefix.len() - 1] + u32::from(b));
    }
    for (x, o) in out.iter_mut().enumerate() {
        let lo = x.saturating_sub(r);
        let hi = (x + r + 1).min(line.len());
        *o = u8::from(prefix[hi] > prefix[lo]);
    }
}

fn transpose(data: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut out = vec![0; data.len()];
    for y in 0..h {
        for x in 0..w {
            out[x * h + y] = data[y * w + x];
        }
    }
    out
}

fn from_bytes(like: &Mask, data: Vec<u8>) -> Mask {
    Mask::from_vec(like.width(), like.height(), data)
        .unwrap_or_else(|| Mask::new(like.width(), like.height()))
}

/// Grows the mask by a square of side `2r + 1`: rows, then columns.
fn dilate(m: &Mask, r: u32) -> Mask {
    let (w, h, r) = (m.width() as usize, m.height() as usize, r as usize);
    let mut rows = vec![0; w * h];
    for (src, dst) in m.as_bytes().chunks(w).zip(rows.chunks_mut(w)) {
        spread_line(src, dst, r);
    }
    let cols = transpose(&rows, w, h);
    let mut spread = vec![0; w * h];
    for (src, dst) in cols.chunks(h).zip(spread.chunks_mut(h)) {
        spread_line(src, dst, r);
    }
    from_bytes(m, transpose(&spread, h, w))
}

/// Shrinks the mask by `r`: the complement's dilation. Outside the image counts as
/// background of the complement, so a region is not eaten from the image border.
fn erode(m: &Mask, r: u32) -> Mask {
    let inverse: Vec<u8> = m.as_bytes().iter().map(|&b| 1 - b).collect();
    let grown = dilate(&from_bytes(m, inverse), r);
    from_bytes(m, grown.as_bytes().iter().map(|&b| 1 - b).collect())
}

/// The region grown by `r` on one side only: per row, the part of the dilation beyond the
/// region's own extent on that side. Takes the other side when the region touches the
/// image edge on this one; returns the side it took.
fn spill(m: &Mask, r: u32, side: Side) -> (Mask, Side) {
    let grown = dilate(m, r);
    let w = m.width() as usize;
    let build = |side: Side| {
        let mut out = m.as_bytes().to_vec();
        for (y, row) in m.as_bytes().chunks(w).enumerate() {
            let (Some(x0), Some(x1)) = (
                row.iter().position(|&b| b == 1),
                row.iter().rposition(|&b| b == 1),
            ) else {
                continue;
            };
            let g = &grown.as_bytes()[y * w..(y + 1) * w];
            let range = match side {
                Side::Left => 0..x0,
                Side::Right => x1 + 1..w,
            };
            for x in range {
                out[y * w + x] |= g[x];
            }
        }
        from_bytes(m, out)
    };
    let out = build(side);
    if out.as_bytes() != m.as_bytes() {
        return (out, side);
    }
    (build(side.other()), side.other())
}

/// The region moved `dx` pixels sideways.
fn shift(m: &Mask, dx: u32, side: Side) -> Mask {
    let w = m.width() as usize;
    let dx = dx as usize;
    let mut out = vec![0; m.as_bytes().len()];
    for (src, dst) in m.as_bytes().chunks(w).zip(out.chunks_mut(w)) {
        if dx >= w {
            continue;
        }
        match side {
            Side::Left => dst[..w - dx].copy_from_slice(&src[dx..]),
            Side::Right => dst[dx..].copy_from_slice(&src[..w - dx]),
        }
    }
    from_bytes(m, out)
}

/// The region without its far end: the top `frac` of the rows it spans (the camera looks
/// level, so farther ground is higher in the image).
fn cut_far(m: &Mask, frac: f64) -> Mask {
    let w = m.width() as usize;
    let rows: Vec<usize> = m
        .as_bytes()
        .chunks(w)
        .enumerate()
        .filter(|(_, r)| r.contains(&1))
        .map(|(y, _)| y)
        .collect();
    let (Some(&top), Some(&bottom)) = (rows.first(), rows.last()) else {
        return m.clone();
    };
    let cut = top + ((bottom - top) as f64 * frac).round() as usize;
    let mut out = m.as_bytes().to_vec();
    out[..cut * w].fill(0);
    from_bytes(m, out)
}

fn xor(a: &Mask, b: &Mask) -> Mask {
    let data = a.as_bytes().iter().zip(b.as_bytes()).map(|(x, y)| x ^ y);
    from_bytes(a, data.collect())
}

/// Mean (x, y) of a mask's pixels.
fn centroid(m: &Mask) -> Option<(f64, f64)> {
    let w = m.width() as usize;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for (i, _) in m.as_bytes().iter().enumerate().filter(|(_, b)| **b == 1) {
        sx += (i % w) as f64;
        sy += (i / w) as f64;
        n += 1.0;
    }
    (n > 0.0).then(|| (sx / n, sy / n))
}

/// One pin on the difference pixel nearest its centroid, sometimes a second on another
/// part of it.
fn pins_on(diff: &Mask, rng: &mut Rng) -> Vec<Pin> {
    let Some((cx, cy)) = centroid(diff) else {
        return Vec::new();
    };
    let w = diff.width() as usize;
    let on: Vec<(f64, f64)> = diff
        .as_bytes()
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == 1)
        .map(|(i, _)| ((i % w) as f64, (i / w) as f64))
        .collect();
    let dist = |p: &(f64, f64), q: (f64, f64)| (p.0 - q.0).hypot(p.1 - q.1);
    let Some(&first) = on
        .iter()
        .min_by(|a, b| dist(a, (cx, cy)).total_cmp(&dist(b, (cx, cy))))
    else {
        return Vec::new();
    };
    let pin = |(x, y): (f64, f64)| Pin {
        x: (x + 0.5) as f32,
        y: (y + 0.5) as f32,
    };
    let mut pins = vec![pin(first)];
    let second = *rng.pick(&on);
    if rng.chance(0.5) && dist(&second, first) > diff.width() as f64 / 10.0 {
        pins.push(pin(second));
    }
    pins
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(w: u32, h: u32, x0: u32, y0: u32, x1: u32, y1: u32) -> Mask {
        let mut m = Mask::new(w, h);
        for y in y0..y1 {
            m.fill_span(y, x0, x1, true);
        }
        m
    }

    /// Pixels only: `Mask`'s equality also compares the dirty rectangle.
    fn same(a: &Mask, b: &Mask) -> bool {
        a.as_bytes() == b.as_bytes()
    }

    #[test]
    fn dilate_and_erode_grow_and_shrink_by_the_radius() {
        let m = block(20, 10, 5, 3, 9, 6);
        assert!(same(&dilate(&m, 1), &block(20, 10, 4, 2, 10, 7)));
        assert!(same(&erode(&m, 1), &block(20, 10, 6, 4, 8, 5)));
        // Touching the border: erosion does not eat from outside the image.
        let edge = block(20, 10, 0, 4, 6, 10);
        assert!(same(&erode(&edge, 1), &block(20, 10, 0, 5, 5, 10)));
    }

    #[test]
    fn flaws_change_one_side_or_end() {
        let m = block(40, 20, 10, 5, 20, 15);
        let (spilt, side) = spill(&m, 3, Side::Left);
        assert!(same(&spilt, &block(40, 20, 7, 5, 20, 15)) && side == Side::Left);
        assert!(same(
            &shift(&m, 4, Side::Right),
            &block(40, 20, 14, 5, 24, 15)
        ));
        assert!(same(&cut_far(&m, 0.4), &block(40, 20, 10, 9, 20, 15)));
        // At the image's left edge the spill goes right instead.
        let (spilt, side) = spill(&block(40, 20, 0, 5, 20, 15), 3, Side::Left);
        assert!(same(&spilt, &block(40, 20, 0, 5, 23, 15)) && side == Side::Right);
    }
}
