//! The names in the Talk2Car-RegSeg (RNR) release layout: its two JSON files, the mask
//! folder, the split keys and the mask files' names. The RNR writer (`rnr`) and the
//! selection (`select`, which names each sample's mask) both follow them.

use regseg_core::sample::Split;

pub const TRAINVAL_FILE: &str = "talk2car_w_rpn_no_duplicates.json";
pub const TEST_FILE: &str = "talk2car_test.json";
/// The mask folder's name in the reference loader (`os.path.join(root, "val_masks_new")`).
pub const MASK_DIR: &str = "val_masks_new";

/// The split's key in the RNR files and mask names; `None` for Talk2Car's official test
/// split, which the RNR layout does not hold.
pub fn split_key(split: Split) -> Option<&'static str> {
    match split {
        Split::Train => Some("train"),
        Split::Val => Some("val"),
        Split::RegsegTest => Some("test"),
        Split::Test => None,
    }
}

/// `val_masks_new/gt_img_ann_{key}_{idx}.png`.
pub fn mask_path(key: &str, idx: u32) -> String {
    format!("{MASK_DIR}/gt_img_ann_{key}_{idx}.png")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_keys_and_mask_names_match_the_release() {
        assert_eq!(split_key(Split::RegsegTest), Some("test"));
        assert_eq!(split_key(Split::Test), None);
        assert_eq!(
            mask_path("train", 42),
            "val_masks_new/gt_img_ann_train_42.png"
        );
    }
}
