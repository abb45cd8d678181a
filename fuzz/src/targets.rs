//! The fuzz targets, one function each, over regseg-core, regseg-workflow and regseg-text
//! (the fuzz crate's dependencies; the main package's tests include this file too).

use std::cell::RefCell;
use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};

use regseg_core::mask_store::sha256_hex;
use regseg_core::project::Project;

/// The fixed parts of the project the file targets read: its project file and a few
/// samples (those the event seeds name), from the sample project.
const PROJECT_JSON: &[u8] = include_bytes!("../fixtures/project.json");
const SAMPLES_JSONL: &[u8] = include_bytes!("../fixtures/samples.jsonl");

/// Parts of one input that go to different files are separated by a NUL byte (no text
/// format here has one).
fn parts(data: &[u8]) -> impl Iterator<Item = &[u8]> {
    data.split(|&b| b == 0)
}

/// Removes this process's scratch folder (the tests call it when done).
pub fn remove_scratch() {
    let _ = fs::remove_dir_all(scratch());
}

/// This process's scratch folder (in memory where `/dev/shm` exists).
fn scratch() -> &'static Path {
    use std::sync::OnceLock;
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = Path::new("/dev/shm");
        let base = if base.is_dir() {
            base.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        // One thread for the import's image checks: the fuzzer runs one input at a time.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build_global();
        let dir = base.join(format!("regseg-fuzz-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("scratch folder");
        dir
    })
}

/// A fresh project folder `name` under the scratch folder with `project_json` and
/// `samples` written; returns its root.
fn project_dir(name: &str, project_json: &[u8], samples: &[u8]) -> PathBuf {
    let root = scratch().join(name);
    let _ = fs::remove_dir_all(&root);
    for sub in ["samples", "events", "masks", "drafts", "images"] {
        fs::create_dir_all(root.join(sub)).expect("project folder");
    }
    fs::write(root.join("project.json"), project_json).expect("project.json");
    fs::write(root.join("samples/samples.jsonl"), samples).expect("samples.jsonl");
    root
}

/// Opens a project and uses what a project's opener uses: every sample's image path
/// (the confinement rule), and the workflow over its (empty) logs.
fn open_project(root: &Path) {
    let Ok(project) = Project::open(root) else {
        return;
    };
    for s in project.samples() {
        let _ = project.image_file(s);
        let _ = s.box_in_image();
    }
    if let Ok(wf) = regseg_workflow::Workflow::open(&project, None) {
        let _ = regseg_workflow::status::of_workflow(project.samples(), &wf);
    }
}

/// `events/<user>.jsonl`: the input's NUL-separated parts are the logs of max (the
/// maintainer), ana, ben, rev-kim and rev-lee, in that order. The workflow reads and
/// folds them (log reader, rules, fold), then `verify` reads them again.
pub fn event_log(data: &[u8]) {
    thread_local! {
        static ROOT: PathBuf = project_dir("events", PROJECT_JSON, SAMPLES_JSONL);
        static PROJECT: RefCell<Option<Project>> = const { RefCell::new(None) };
    }
    let root = ROOT.with(|r| r.clone());
    let events = root.join("events");
    let _ = fs::remove_dir_all(&events);
    fs::create_dir_all(&events).expect("events folder");
    let users = ["max", "ana", "ben", "rev-kim", "rev-lee"];
    for (user, log) in users.iter().zip(parts(data)) {
        fs::write(events.join(format!("{user}.jsonl")), log).expect("log");
    }
    PROJECT.with(|p| {
        let mut p = p.borrow_mut();
        let project = p.get_or_insert_with(|| Project::open(&root).expect("fixture project"));
        if let Ok(wf) = regseg_workflow::Workflow::open(project, None) {
            let _ = regseg_workflow::status::of_workflow(project.samples(), &wf);
            let _ = wf.integrity_hint();
            let _ = regseg_workflow::review_queue::awaiting_vote(
                project.samples(),
                wf.state(),
                "rev-kim",
            );
        }
        let report = regseg_workflow::verify::verify(project);
        let _ = report.to_text();
    });
    // The reader alone, from the start and resumed from its own cursor.
    let log = events.join("ana.jsonl");
    let cursor = regseg_workflow::log::LogCursor::default();
    if let Ok(read) = regseg_workflow::log::read_from(&log, &cursor) {
        let again = regseg_workflow::log::read_from(&log, &read.cursor).expect("re-read");
        assert!(again.events.is_empty(), "a resumed read found events again");
    }
}

/// One log, `events/ana.jsonl`, through the log reader alone (each line parsed as an
/// event, the owner, seq and hash-chain checks), from the start and resumed from its own
/// cursor; every event it counts writes as a line that reads back as the same event.
pub fn event_line(data: &[u8]) {
    use regseg_workflow::Event;
    use regseg_workflow::log::{LogCursor, read_from};
    let dir = scratch().join("event_line");
    let _ = fs::create_dir_all(&dir);
    let log = dir.join("ana.jsonl");
    fs::write(&log, data).expect("log");
    let Ok(read) = read_from(&log, &LogCursor::default()) else {
        return;
    };
    for e in &read.events {
        let _ = (e.id(), e.order_key(), e.kind.sample(), e.kind.name());
        let line = serde_json::to_string(e).expect("an event serialises");
        let back: Event = serde_json::from_str(&line).expect("a written event parses");
        assert_eq!(&back, e, "an event changed through its own line");
    }
    let again = read_from(&log, &read.cursor).expect("re-read");
    assert!(again.events.is_empty(), "a resumed read found events again");
}

/// A log line by line with the caps: the input's first byte sets a small line cap (1 to
/// 256 bytes) for the capped line reader alone, which must give back exactly the input's
/// lines (those over the cap as their length and SHA-256); the rest is `ana`'s log through
/// the reader with the real caps, where no counted event passes the caps on marks and
/// no line over [`MAX_LINE`](regseg_workflow::capped_lines::MAX_LINE) is counted.
pub fn log_line_caps(data: &[u8]) {
    use regseg_workflow::capped_lines::{CappedLines, MAX_LINE, Piece};
    use regseg_workflow::log::{LogCursor, read_from};
    use sha2::{Digest, Sha256};
    let Some((&first, rest)) = data.split_first() else {
        return;
    };
    let cap = usize::from(first) + 1;
    let mut lines = CappedLines::new(std::io::BufReader::with_capacity(7, rest), cap);
    let mut at = 0usize;
    while let Some((piece, complete)) = lines.next_line().expect("reading a slice") {
        let len = usize::try_from(piece.len()).expect("a slice's length");
        let bytes = &rest[at..at + len];
        match piece {
            Piece::Line(l) => {
                assert!(l.len() <= cap, "a held line passes the cap");
                assert_eq!(l, bytes);
            }
            Piece::TooLong { len, hash } => {
                assert!(len as usize > cap, "a line within the cap was skipped");
                assert_eq!(hash, <[u8; 32]>::from(Sha256::digest(bytes)));
            }
        }
        at += len;
        assert_eq!(complete, rest.get(at) == Some(&b'\n'));
        at += usize::from(complete);
    }
    assert_eq!(at, rest.len(), "every byte is in a line");
    let dir = scratch().join("log_line_caps");
    let _ = fs::create_dir_all(&dir);
    let log = dir.join("ana.jsonl");
    fs::write(&log, rest).expect("log");
    let Ok(read) = read_from(&log, &LogCursor::default()) else {
        return;
    };
    for e in &read.events {
        assert!(
            e.kind.marks_within_caps().is_ok(),
            "{} counted past the caps",
            e.id()
        );
    }
    let mut counted = read.lines.iter().peekable();
    for (n, line) in rest.split(|&b| b == b'\n').enumerate() {
        if counted.next_if(|&&l| l == n + 1).is_some() {
            assert!(
                line.len() <= MAX_LINE,
                "line {} counted past the cap",
                n + 1
            );
        }
    }
}

/// `samples/samples.jsonl` under the sample project's `project.json`.
pub fn samples_jsonl(data: &[u8]) {
    open_project(&project_dir("samples", PROJECT_JSON, data));
}

/// `project.json` over a few of the sample project's samples.
pub fn project_json(data: &[u8]) {
    open_project(&project_dir("project", data, SAMPLES_JSONL));
}

/// A draft: the input's first part is the record (`<token>.json`, with `@SHA@`
/// replaced by the PNG's SHA-256, so the fuzzer gets past the hash check), the second
/// the mask (`<token>.png`).
pub fn draft(data: &[u8]) {
    const TOKEN: &str = "aba3dffa03a427439e86dcb7d4246c77";
    let mut it = parts(data);
    let json = it.next().unwrap_or_default();
    let png = it.next().unwrap_or_default();
    let hash = sha256_hex(png);
    let json = replace(json, b"@SHA@", hash.as_bytes());
    let dir = scratch().join("drafts");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("drafts folder");
    fs::write(dir.join(format!("{TOKEN}.json")), &json).expect("record");
    fs::write(dir.join(format!("{TOKEN}.png")), png).expect("png");
    let store = regseg_core::drafts::DraftStore::at(dir);
    if let Ok(Some(d)) = store.load(TOKEN) {
        assert_eq!(d.token, TOKEN);
    }
    let _ = store.tokens();
}

fn replace(hay: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(hay.len());
    let mut i = 0;
    while i < hay.len() {
        if hay[i..].starts_with(from) {
            out.extend_from_slice(to);
            i += from.len();
        } else {
            out.push(hay[i]);
            i += 1;
        }
    }
    out
}

/// A Talk2Car command file or an RNR release file (the input's first part), imported
/// with an image folder that holds one image, `img_val_0.jpg` (the second part).
pub fn talk2car(data: &[u8]) {
    use regseg_workflow::talk2car_import::{ImageFolders, import_files};
    let mut it = parts(data);
    let json = it.next().unwrap_or_default();
    let image = it.next();
    let dir = scratch().join("talk2car");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(dir.join("images")).expect("import folder");
    let file = dir.join("commands.json");
    fs::write(&file, json).expect("command file");
    if let Some(img) = image {
        fs::write(dir.join("images/img_val_0.jpg"), img).expect("image");
    }
    let folders = ImageFolders {
        main: dir.join("images"),
        regseg_test: None,
    };
    let outcome = import_files(&[file], &folders);
    let _ = outcome.report.to_text(20);
    let _ = serde_json::to_string(&outcome.report);
    for s in &outcome.samples {
        regseg_core::project::check_sample(s)
            .expect("an imported sample passes the project's check");
    }
}

/// Mask PNG bytes: whatever decodes encodes and decodes back to the same mask.
pub fn mask_png(data: &[u8]) {
    use regseg_core::mask_png::{decode_png, decode_png_expecting, encode_png};
    let Ok(mask) = decode_png(data) else {
        return;
    };
    if mask.width() > 0 && mask.height() > 0 {
        let again = decode_png(&encode_png(&mask)).expect("our own PNG decodes");
        assert!(again == mask, "PNG round trip changed the mask");
    }
    decode_png_expecting(data, mask.width(), mask.height()).expect("decodes at its own size");
}

/// An RLE: `<height> <width>\n<compressed counts>`, or a COCO JSON object (`{"size":
/// [h, w], "counts": ...}`). Whatever decodes re-encodes to an RLE of the same mask.
pub fn rle(data: &[u8]) {
    use regseg_core::rle::{Rle, decode, encode};
    let parsed = if data.first() == Some(&b'{') {
        let Ok(v) = serde_json::from_slice::<serde_json::Value>(data) else {
            return;
        };
        Rle::from_json(&v)
    } else {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        let (size, counts) = text.split_once('\n').unwrap_or((text, ""));
        let mut dims = size.split_whitespace().map(str::parse::<u32>);
        let (Some(Ok(h)), Some(Ok(w))) = (dims.next(), dims.next()) else {
            return;
        };
        Rle::from_string_counts(h, w, counts)
    };
    let Ok(rle) = parsed else {
        return;
    };
    let _ = (rle.area(), rle.bbox(), rle.to_json(false));
    let s = rle.to_string_counts();
    let back = Rle::from_string_counts(rle.height, rle.width, &s).expect("our own string parses");
    assert_eq!(back, rle, "string round trip changed the counts");
    let Ok(mask) = decode(&rle) else {
        return;
    };
    let again = decode(&encode(&mask)).expect("our own RLE decodes");
    assert!(again == mask, "RLE round trip changed the mask");
}

/// An export's `manifest.json`: the self-hash check and the parser.
pub fn manifest(data: &[u8]) {
    use regseg_workflow::export::manifest::Manifest;
    let _ = Manifest::self_check(data);
    if let Ok(m) = Manifest::parse(data) {
        let bytes = m.to_bytes();
        Manifest::self_check(&bytes).expect("our own manifest checks");
        Manifest::parse(&bytes).expect("our own manifest parses");
    }
}

/// A model file (safetensors): the header and its metadata as `Model::load` reads them
/// before any tensor reaches libtorch, the tensors' table, and the vocabulary built from
/// the words (and, for an f32 `vocabulary.vectors`, the vectors).
pub fn model_header(data: &[u8]) {
    use regseg_text::model_header::{Header, VOCAB_TENSOR, metadata_of, parse};
    use regseg_text::vocab::Vocabulary;
    let path = Path::new("fuzz.model");
    let _ = metadata_of(data, path);
    let st = parse(data, path);
    if let Ok(st) = &st {
        for (_, view) in st.tensors() {
            let _ = (view.dtype(), view.shape(), view.data().len());
        }
    }
    let Ok(header) = Header::read(data, path) else {
        return;
    };
    let _ = serde_json::to_string(&header.config);
    let _ = serde_json::to_string(&header.provenance);
    let dim = header.config.word_dim.max(0) as usize;
    let meta = header.vocab;
    let vocab = match meta.kind.as_str() {
        "learned" => Some(Vocabulary::learned(meta.words.iter().skip(2).cloned(), dim)),
        "vectors" => {
            let flat = match &st {
                Ok(st) => match st.tensor(VOCAB_TENSOR) {
                    Ok(v) if v.dtype() == safetensors::Dtype::F32 => v
                        .data()
                        .chunks_exact(4)
                        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                        .collect(),
                    _ => Vec::new(),
                },
                Err(_) => Vec::new(),
            };
            Vocabulary::vectors(meta.words, flat, dim)
                .and_then(|v| v.with_unknown_row(meta.unknown_row))
                .ok()
        }
        _ => None,
    };
    if let Some(v) = vocab {
        let _ = (v.len(), v.words().len());
    }
}

/// A model config alone (the JSON a model file's header holds as `regseg.config`, or
/// hand-written): whatever `ModelConfig::validate` accepts is within the bounds every
/// size of the network and its inputs is taken from, so building them cannot overflow or
/// exhaust memory; and it reads back from its own JSON unchanged.
pub fn model_config(data: &[u8]) {
    use regseg_text::config::{self, Embedding, ModelConfig};
    let Ok(c) = serde_json::from_slice::<ModelConfig>(data) else {
        return;
    };
    if c.validate().is_err() {
        return;
    }
    let p = &c.preprocessing;
    assert!((64..=config::MAX_IMAGE_SIZE).contains(&p.image_size) && p.image_size % 32 == 0);
    assert!((1..=config::MAX_WORDS).contains(&p.max_words));
    assert!(p.mean.iter().all(|m| m.is_finite()));
    assert!(p.std.iter().all(|s| s.is_finite() && *s > 0.0));
    assert!(c.grid() >= 2);
    assert!(c.threshold.is_finite() && c.dropout.is_finite());
    // The largest tensors it sizes (the image, the words, a learned table, the widest
    // convolutions' weights): each product exists and stays under 2^31 elements.
    let mul = |dims: &[i64]| {
        dims.iter()
            .try_fold(1i64, |acc, &d| acc.checked_mul(d))
            .filter(|&n| (1..1 << 31).contains(&n))
    };
    let table = match c.embedding {
        Embedding::Learned { vocab_size } => mul(&[vocab_size, c.word_dim]),
        Embedding::Glove => Some(1),
    };
    for (what, n) in [
        ("image", mul(&[3, p.image_size, p.image_size])),
        ("words", mul(&[p.max_words, c.word_dim])),
        ("learned table", table),
        ("feed-forward", mul(&[c.channels, c.ff_dim])),
        ("ASPP", mul(&[c.aspp_channels, c.channels, 9])),
        ("head", mul(&[c.head_widths[0], c.aspp_channels, 9])),
    ] {
        assert!(
            n.is_some(),
            "{what}: a validated config sizes an unbounded tensor"
        );
    }
    let json = serde_json::to_string(&c).expect("a config serialises");
    let back: ModelConfig = serde_json::from_str(&json).expect("its JSON reads back");
    assert_eq!(back, c);
    assert!(back.validate().is_ok());
}

/// GloVe: the first byte picks the form. Even: GloVe text lines, vectors of 1 to 4
/// dimensions (the byte), kept for a few words, then the subset through its
/// safetensors cache and back. Odd: the cache file itself.
pub fn glove(data: &[u8]) {
    use regseg_text::glove::{GloveSubset, read_glove_subset};
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    if mode & 1 == 1 {
        let _ = GloveSubset::from_safetensors(rest);
        return;
    }
    let dim = (mode as usize >> 1) % 4 + 1;
    let vocabulary: HashSet<String> = ["the", "car", "left", "turn", "<unk>", "é", ""]
        .into_iter()
        .map(String::from)
        .collect();
    let Ok((subset, report)) = read_glove_subset(rest, &vocabulary, dim) else {
        return;
    };
    assert!(report.problems.len() as u64 <= report.skipped());
    assert_eq!(subset.dim(), dim);
    for w in subset.words() {
        assert!(vocabulary.contains(w));
        assert_eq!(subset.vector(w).map(<[f32]>::len), Some(dim));
    }
    if let Ok(bytes) = subset.to_safetensors() {
        let back = GloveSubset::from_safetensors(&bytes).expect("our own cache reads");
        assert_eq!(back.words(), subset.words());
    }
}

/// A file `torch.save` wrote (zip or legacy pickle), as `model import-reference` reads
/// it: the bounded pickle reader, the archive layouts, every tensor taken out of its
/// storage.
pub fn torch_file(data: &[u8]) {
    let _ = regseg_text::torch_file::format_of(data);
    if let Ok(sd) = regseg_text::torch_file::state_dict(data) {
        for (name, t) in &sd.tensors {
            let _ = (name.len(), t.shape.len(), t.data.len());
        }
    }
}
