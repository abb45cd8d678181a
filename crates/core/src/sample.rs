//! A sample: one image, one command, the referred object. Written once at import.

use serde::{Deserialize, Serialize};

use super::category::Category;

/// The dataset split a sample belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Val,
    Test,
    /// Talk2Car-RegSeg's Test-RegSeg split (simplified commands on validation images).
    RegsegTest,
}

impl Split {
    pub const ALL: [Split; 4] = [Split::Train, Split::Val, Split::Test, Split::RegsegTest];

    pub fn as_str(&self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
            Split::RegsegTest => "regseg_test",
        }
    }

    pub fn parse(s: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|split| split.as_str() == s)
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The referred object's box in the image: top-left corner and size, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Box2d {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Box2d {
    /// Whether the box lies entirely inside a `width` x `height` image.
    pub fn inside(&self, width: u32, height: u32) -> bool {
        self.x >= 0.0
            && self.y >= 0.0
            && self.w > 0.0
            && self.h > 0.0
            && self.x + self.w <= width as f64
            && self.y + self.h <= height as f64
    }

    /// The part of the box inside the image, or `None` when nothing is.
    pub fn clipped(&self, width: u32, height: u32) -> Option<Box2d> {
        let x0 = self.x.max(0.0);
        let y0 = self.y.max(0.0);
        let x1 = (self.x + self.w).min(width as f64);
        let y1 = (self.y + self.h).min(height as f64);
        (x1 > x0 && y1 > y0).then_some(Box2d {
            x: x0,
            y: y0,
            w: x1 - x0,
            h: y1 - y0,
        })
    }
}

/// The referred object's 3-D box in the camera frame (x right, y down, z forward; metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Box3d {
    pub translation: [f64; 3],
    /// Width, length, height.
    pub size: [f64; 3],
    /// Quaternion (w, x, y, z) as in nuScenes.
    pub rotation: [f64; 4],
}

/// nuScenes identifiers carried over from Talk2Car, kept for traceability.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NuscenesIds {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene_token: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_token: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub box_token: Option<String>,
}

/// One image-command pair: the unit that gets annotated, reviewed and exported.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The Talk2Car `command_token` (or a derived one for Test-RegSeg): the identity.
    pub token: String,
    pub split: Split,
    /// Image path relative to one of the project's image folders.
    pub image: String,
    /// Which of the project's `image_roots` holds the image; `None` means `main`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_root: Option<String>,
    /// Image size, when known at import.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image_size: Option<[u32; 2]>,
    pub command: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub box2d: Option<Box2d>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub box3d: Option<Box3d>,
    /// nuScenes class of the referred object, e.g. `vehicle.car`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub object_class: Option<String>,
    #[serde(default, skip_serializing_if = "is_default_ids")]
    pub nuscenes: NuscenesIds,
    /// Index in the RNR release files (`gt_img_ann_{split}_{idx}.png`), when imported from them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rnr_index: Option<u32>,
    /// Detector proposals from the RNR release (`centernet`), kept for export.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub proposals: Vec<Proposal>,
    /// The category the rules suggested at import (people may override it later).
    pub suggested_category: Category,
}

impl Sample {
    /// A sample with what every sample has: its token, split, image (in the project's
    /// `main` image folder) and command, and the category the rules suggest for the
    /// command. Everything optional is empty; set it with struct update syntax:
    /// `Sample { box2d: Some(b), ..Sample::new(…) }`.
    pub fn new(
        token: impl Into<String>,
        split: Split,
        image: impl Into<String>,
        command: impl Into<String>,
    ) -> Sample {
        let command = command.into();
        Sample {
            token: token.into(),
            split,
            image: image.into(),
            image_root: None,
            image_size: None,
            suggested_category: super::category::suggest(&command).category,
            command,
            box2d: None,
            box3d: None,
            object_class: None,
            nuscenes: NuscenesIds::default(),
            rnr_index: None,
            proposals: Vec::new(),
        }
    }

    pub fn image_root(&self) -> &str {
        self.image_root.as_deref().unwrap_or("main")
    }

    /// The referred box as exports write it: clipped to the image when its size is
    /// known, and none when nothing of it lies inside (a hand-edited record may hold one).
    pub fn box_in_image(&self) -> Option<Box2d> {
        match (self.box2d, self.image_size) {
            (Some(b), Some([w, h])) => b.clipped(w, h),
            (b, _) => b.filter(|b| b.w > 0.0 && b.h > 0.0),
        }
    }
}

fn is_default_ids(ids: &NuscenesIds) -> bool {
    *ids == NuscenesIds::default()
}

/// A detector box with its score.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    pub bbox: Box2d,
    pub score: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_names_round_trip() {
        for s in Split::ALL {
            assert_eq!(Split::parse(s.as_str()), Some(s));
        }
        assert_eq!(Split::parse("validation"), None);
    }

    #[test]
    fn box_clipping() {
        let b = Box2d {
            x: -10.0,
            y: 850.0,
            w: 50.0,
            h: 100.0,
        };
        assert!(!b.inside(1600, 900));
        let c = b.clipped(1600, 900).unwrap();
        assert_eq!((c.x, c.y, c.w, c.h), (0.0, 850.0, 40.0, 50.0));
        let outside = Box2d {
            x: 1700.0,
            y: 0.0,
            w: 10.0,
            h: 10.0,
        };
        assert!(outside.clipped(1600, 900).is_none());
    }
}
