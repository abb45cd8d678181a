//! RefCOCO-style export, what referring-segmentation code (CRIS, LAVT, the REFER API)
//! reads: a COCO `instances.json` (images, one annotation per command with its mask as a
//! compressed COCO RLE, `bbox` and `area` as pycocotools computes them, one category
//! `navigable_region`) and `refs.json`, one entry per command: `ref_id`, `ann_id`,
//! `image_id`, `split`, `file_name`, `sentences: [{sent_id, sent, raw, tokens}]`,
//! `sent_ids`, `category_id`, and our extras `command_token`, `action_category`,
//! `referred_box` (`[x, y, w, h]` or null).
//!
//! Ids start at 1 and follow the export order (split, release index, token); images get
//! ids in the order of their first command. Image sizes are the masks' (a mask is at its
//! image's full resolution), so no image has to be read.

use std::collections::HashMap;

use serde::Serialize;

use super::select::Selection;

pub const INSTANCES_FILE: &str = "instances.json";
pub const REFS_FILE: &str = "refs.json";
pub const CATEGORY_ID: u32 = 1;
pub const CATEGORY_NAME: &str = "navigable_region";

/// One mask's COCO RLE, computed in parallel before the JSON is assembled.
#[derive(Clone, Debug, PartialEq)]
pub struct RleInfo {
    /// The compressed COCO counts string.
    pub counts: String,
    pub area: u64,
    pub bbox: [f64; 4],
    pub height: u32,
    pub width: u32,
}

#[derive(Serialize)]
struct Info {
    description: &'static str,
    version: &'static str,
}

#[derive(Serialize)]
struct Image<'a> {
    id: u64,
    file_name: &'a str,
    width: u32,
    height: u32,
}

#[derive(Serialize)]
struct Segmentation<'a> {
    size: [u32; 2],
    counts: &'a str,
}

#[derive(Serialize)]
struct Annotation<'a> {
    id: u64,
    image_id: u64,
    category_id: u32,
    segmentation: Segmentation<'a>,
    area: u64,
    bbox: [f64; 4],
    iscrowd: u8,
}

#[derive(Serialize)]
struct CategoryRecord {
    id: u32,
    name: &'static str,
    supercategory: &'static str,
}

#[derive(Serialize)]
struct Instances<'a> {
    info: Info,
    images: Vec<Image<'a>>,
    annotations: Vec<Annotation<'a>>,
    categories: Vec<CategoryRecord>,
}

#[derive(Serialize)]
struct Sentence<'a> {
    sent_id: u64,
    sent: String,
    raw: &'a str,
    tokens: Vec<String>,
}

#[derive(Serialize)]
struct Ref<'a> {
    ref_id: u64,
    ann_id: u64,
    image_id: u64,
    split: &'static str,
    file_name: &'a str,
    sentences: Vec<Sentence<'a>>,
    sent_ids: Vec<u64>,
    category_id: u32,
    command_token: &'a str,
    action_category: &'static str,
    referred_box: Option<[f64; 4]>,
}

/// Words as referring-expression code expects them: lower case, split on anything that is
/// not a letter, digit or inner apostrophe.
pub fn tokens(command: &str) -> Vec<String> {
    command
        .to_lowercase()
        .split(|c: char| !(c.is_alphanumeric() || c == '\''))
        .map(|w| w.trim_matches('\''))
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

/// `instances.json` and `refs.json`; `rles[i]` belongs to `sel.items[i]`.
pub fn json_files(sel: &Selection<'_>, rles: &[&RleInfo]) -> (Vec<u8>, Vec<u8>) {
    let mut image_ids: HashMap<&str, u64> = HashMap::new();
    let mut images = Vec::new();
    let mut annotations = Vec::with_capacity(sel.items.len());
    let mut refs = Vec::with_capacity(sel.items.len());
    for (n, (item, rle)) in sel.items.iter().zip(rles).enumerate() {
        let id = n as u64 + 1;
        let next = image_ids.len() as u64 + 1;
        let image_id = *image_ids
            .entry(item.image_name.as_str())
            .or_insert_with(|| {
                images.push(Image {
                    id: next,
                    file_name: &item.image_name,
                    width: rle.width,
                    height: rle.height,
                });
                next
            });
        annotations.push(Annotation {
            id,
            image_id,
            category_id: CATEGORY_ID,
            segmentation: Segmentation {
                size: [rle.height, rle.width],
                counts: &rle.counts,
            },
            area: rle.area,
            bbox: rle.bbox,
            iscrowd: 0,
        });
        let words = tokens(&item.sample.command);
        refs.push(Ref {
            ref_id: id,
            ann_id: id,
            image_id,
            split: item.sample.split.as_str(),
            file_name: &item.image_name,
            sentences: vec![Sentence {
                sent_id: id,
                sent: words.join(" "),
                raw: &item.sample.command,
                tokens: words,
            }],
            sent_ids: vec![id],
            category_id: CATEGORY_ID,
            command_token: &item.sample.token,
            action_category: item.category.id(),
            referred_box: item.sample.box_in_image().map(|b| [b.x, b.y, b.w, b.h]),
        });
    }
    let instances = Instances {
        info: Info {
            description: "Talk2Car-RegSeg referring navigable regions, exported by regseg",
            version: env!("CARGO_PKG_VERSION"),
        },
        images,
        annotations,
        categories: vec![CategoryRecord {
            id: CATEGORY_ID,
            name: CATEGORY_NAME,
            supercategory: "road",
        }],
    };
    (
        serde_json::to_vec(&instances).expect("COCO records serialise"),
        serde_json::to_vec(&refs).expect("refs serialise"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_lower_case_words() {
        assert_eq!(
            tokens("Park behind the  RED van, don't stop!"),
            ["park", "behind", "the", "red", "van", "don't", "stop"]
        );
        assert_eq!(tokens("'quoted' 2nd-lane"), ["quoted", "2nd", "lane"]);
        assert!(tokens("  ?! ").is_empty());
    }
}
