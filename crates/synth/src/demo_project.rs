//! `regseg synth --demo-project DIR`: the embedded sample project (`dataset/sample/`).
//!
//! The scenes are rendered into a scratch folder, one image per scene to stay small, and
//! imported into a new project exactly as `regseg import talk2car --copy-images` does; then
//! the scripted team of [`demo_team`](super::demo_team) works on them through the workflow
//! API, starting from the ground-truth regions the renderer wrote.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, bail};

use regseg_core::category::Category;
use regseg_core::mask_png;
use regseg_core::project::{Member, Project, Role};
use regseg_workflow::new_project::{ImportRequest, create_from};
use regseg_workflow::rnr_masks::find_mask;
use regseg_workflow::talk2car_import::{ImageFolders, import_files};

use super::demo_team::{self, MAINTAINER, TeamSummary, Truth};
use super::{ImageLayout, Split, SynthConfig, SynthSummary, generate_with_layout};

pub use regseg_workflow::sample_project::PROJECT_NAME;

#[derive(Clone, Debug)]
pub struct DemoConfig {
    pub scenes: usize,
    pub seed: u64,
    pub width: u32,
    pub height: u32,
}

impl Default for DemoConfig {
    /// The committed sample: about 125 commands, 6 MB of images at 1600 x 900.
    fn default() -> DemoConfig {
        DemoConfig {
            scenes: 40,
            seed: 20_261_213,
            width: 1600,
            height: 900,
        }
    }
}

#[derive(Clone, Debug)]
pub struct DemoSummary {
    pub synth: SynthSummary,
    pub team: TeamSummary,
}

/// Renders, imports and works the demo project into `dir` (which must not exist or be
/// empty).
pub fn build(config: &DemoConfig, dir: &Path) -> anyhow::Result<DemoSummary> {
    // Refuse before spending time on rendering; `Project::create` checks again.
    if fs::read_dir(dir).is_ok_and(|mut entries| entries.next().is_some()) {
        bail!(
            "{}: refusing to create the demo project in a folder that is not empty",
            dir.display()
        );
    }
    let scratch = Scratch::new()?;
    let root = scratch.0.as_path();
    let synth_config = SynthConfig {
        scenes: config.scenes,
        seed: config.seed,
        width: config.width,
        height: config.height,
        split: Split::Val,
        overlays: false,
        roughness: None,
    };
    let synth = generate_with_layout(&synth_config, ImageLayout::PerScene, root)?;

    let files = [
        root.join("val_commands.json"),
        root.join("talk2car_w_rpn_no_duplicates.json"),
    ];
    let folders = ImageFolders {
        main: root.join("imgs"),
        regseg_test: None,
    };
    let outcome = import_files(&files, &folders);
    let report = &outcome.report;
    if outcome.samples.len() != synth.commands
        || report.images_missing + report.images_unreadable > 0
    {
        bail!(
            "the rendered scenes did not import cleanly:\n{}",
            report.to_text(20)
        );
    }
    let req = ImportRequest {
        name: Some(PROJECT_NAME.into()),
        // The maintainer alone; they put the rest of the team on the roster with events.
        roster: vec![Member {
            name: MAINTAINER.into(),
            roles: vec![Role::Maintainer],
        }],
        copy_images: true,
        ..ImportRequest::new(files.to_vec(), folders, dir.to_path_buf(), MAINTAINER)
    };
    let project = create_from(&req, outcome)
        .map_err(|f| f.error)
        .with_context(|| format!("creating the demo project in {}", dir.display()))?
        .project;

    let truth = read_truth(&project, root)?;
    let team = demo_team::run(&project, &truth, config.seed)
        .with_context(|| format!("running the demo team on {}", dir.display()))?;
    Ok(DemoSummary { synth, team })
}

/// Every sample's ground truth: the RNR mask the renderer wrote beside the command files,
/// and the category it wrote the command for (`synth_category`, which the importer does
/// not read).
fn read_truth(project: &Project, rendered: &Path) -> anyhow::Result<HashMap<String, Truth>> {
    let commands_path = rendered.join("val_commands.json");
    let commands: serde_json::Value = serde_json::from_slice(
        &fs::read(&commands_path)
            .with_context(|| format!("reading {}", commands_path.display()))?,
    )
    .with_context(|| format!("parsing {}", commands_path.display()))?;
    let categories: HashMap<&str, Category> = commands["commands"]
        .as_array()
        .map(Vec::as_slice)
        .unwrap_or_default()
        .iter()
        .filter_map(|r| {
            let token = r["command_token"].as_str()?;
            Some((token, Category::parse(r["synth_category"].as_str()?)?))
        })
        .collect();
    let dirs = [rendered.to_path_buf()];
    let mut truth = HashMap::with_capacity(project.samples().len());
    for sample in project.samples() {
        let path = find_mask(&dirs, sample)
            .with_context(|| format!("no rendered mask for sample {}", sample.token))?;
        let region = match sample.image_size {
            Some([w, h]) => mask_png::read_png_file_expecting(&path, w, h),
            None => mask_png::read_png_file(&path),
        }
        .with_context(|| format!("reading {}", path.display()))?;
        let category = *categories
            .get(sample.token.as_str())
            .with_context(|| format!("no synth_category for sample {}", sample.token))?;
        truth.insert(sample.token.clone(), Truth { region, category });
    }
    Ok(truth)
}

/// A scratch folder under the system's temporary folder, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new() -> anyhow::Result<Scratch> {
        // Unique within the process too: tests build demo projects in parallel.
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let path = std::env::temp_dir().join(format!(
            "regseg-demo-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        if path.exists() {
            // Left by an earlier process with the same id that did not finish.
            fs::remove_dir_all(&path).with_context(|| format!("removing {}", path.display()))?;
        }
        fs::create_dir_all(&path).with_context(|| format!("creating {}", path.display()))?;
        Ok(Scratch(path))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        // Best effort: a leftover scratch folder in the temp folder harms nothing.
        let _ = fs::remove_dir_all(&self.0);
    }
}
