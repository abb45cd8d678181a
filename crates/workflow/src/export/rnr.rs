//! The Talk2Car-RegSeg (RNR) release layout, as the reference PyTorch data loader reads it
//! (`root/imgs/<img>`, `root/val_masks_new/gt_img_ann_{split}_{idx}.png`, the split's
//! records from the JSON by integer index, `range(len)`), and as `regseg import talk2car`
//! reads it back:
//!
//! - `talk2car_w_rpn_no_duplicates.json`: `{"train": {idx: record}, "val": {…}}`, records
//!   `{img, command, command_token, referred_object: [x, y, w, h], centernet: [{bbox, score}]}`;
//! - `talk2car_test.json`: `{"test": {idx: {command, img, command_token}}}` for Test-RegSeg
//!   (the release's file has no `command_token`; ours keeps the sample's identity, and the
//!   loader ignores fields it does not use), plus `referred_object` when the sample has one;
//! - masks: the project's 1-bit grayscale PNGs, byte for byte (any value > 0 is foreground).

use std::collections::BTreeSet;

use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use regseg_core::sample::{Box2d, Split};

use super::select::{Selected, Selection};

pub use super::rnr_names::{MASK_DIR, TEST_FILE, TRAINVAL_FILE, mask_path, split_key};

#[derive(Serialize)]
struct Proposal {
    bbox: [f64; 4],
    score: f64,
}

#[derive(Serialize)]
struct TrainValRecord<'a> {
    img: &'a str,
    command: &'a str,
    command_token: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    referred_object: Option<[f64; 4]>,
    centernet: Vec<Proposal>,
}

#[derive(Serialize)]
struct TestRecord<'a> {
    command: &'a str,
    img: &'a str,
    command_token: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    referred_object: Option<[f64; 4]>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    centernet: Vec<Proposal>,
}

fn xywh(b: &Box2d) -> [f64; 4] {
    [b.x, b.y, b.w, b.h]
}

fn proposals(item: &Selected<'_>) -> Vec<Proposal> {
    item.sample
        .proposals
        .iter()
        .map(|p| Proposal {
            bbox: xywh(&p.bbox),
            score: p.score,
        })
        .collect()
}

/// A JSON object whose keys keep the order given (indices in numeric order).
struct Ordered<T>(Vec<(String, T)>);

impl<T: Serialize> Serialize for Ordered<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

fn of_split<'s, 'a>(sel: &'s Selection<'a>, key: &str) -> Vec<&'s Selected<'a>> {
    let mut v: Vec<&Selected<'a>> = sel
        .items
        .iter()
        .filter(|i| split_key(i.sample.split) == Some(key))
        .collect();
    v.sort_by_key(|i| i.rnr_index);
    v
}

fn index_of(item: &Selected<'_>) -> String {
    item.rnr_index.expect("RNR items have an index").to_string()
}

/// The RNR JSON files for the splits exported: `(file name, bytes)`. Both files always
/// carry all their split keys (possibly empty), as the loader looks them up by name.
pub fn json_files(sel: &Selection<'_>, splits: &BTreeSet<Split>) -> Vec<(&'static str, Vec<u8>)> {
    let mut out = Vec::new();
    if splits.contains(&Split::Train) || splits.contains(&Split::Val) {
        let split = |key: &str| {
            Ordered(
                of_split(sel, key)
                    .into_iter()
                    .map(|i| {
                        let rec = TrainValRecord {
                            img: &i.image_name,
                            command: &i.sample.command,
                            command_token: &i.sample.token,
                            referred_object: i.sample.box_in_image().as_ref().map(xywh),
                            centernet: proposals(i),
                        };
                        (index_of(i), rec)
                    })
                    .collect(),
            )
        };
        let file = Ordered(vec![
            ("train".to_string(), split("train")),
            ("val".to_string(), split("val")),
        ]);
        out.push((TRAINVAL_FILE, to_json(&file)));
    }
    if splits.contains(&Split::RegsegTest) {
        let records = Ordered(
            of_split(sel, "test")
                .into_iter()
                .map(|i| {
                    let rec = TestRecord {
                        command: &i.sample.command,
                        img: &i.image_name,
                        command_token: &i.sample.token,
                        referred_object: i.sample.box_in_image().as_ref().map(xywh),
                        centernet: proposals(i),
                    };
                    (index_of(i), rec)
                })
                .collect(),
        );
        let file = Ordered(vec![("test".to_string(), records)]);
        out.push((TEST_FILE, to_json(&file)));
    }
    out
}

fn to_json<T: Serialize>(v: &T) -> Vec<u8> {
    serde_json::to_vec(v).expect("export records serialise")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordered_keeps_numeric_order() {
        let o = Ordered(vec![("2".to_string(), 1), ("10".to_string(), 2)]);
        assert_eq!(serde_json::to_string(&o).unwrap(), r#"{"2":1,"10":2}"#);
    }
}
