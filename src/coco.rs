//! COCO object-detection labels (what Roboflow, CVAT and Label Studio export), read for
//! `fruitcount calibrate`: the images, the categories, and the boxes.
//!
//! Only the fields calibration needs are read; every other field of a COCO file (`info`,
//! `licenses`, `segmentation`, tool-specific attributes) is allowed and ignored.
//!
//! ```
//! let labels = fruitcount::coco::Labels::from_json(r#"{
//!   "images": [{"id": 1, "file_name": "a.png", "width": 640, "height": 480}],
//!   "categories": [{"id": 7, "name": "ripe"}],
//!   "annotations": [{"id": 1, "image_id": 1, "category_id": 7, "bbox": [10, 20, 30, 40]}]
//! }"#)?;
//! assert_eq!(labels.annotations[0].bbox, [10.0, 20.0, 30.0, 40.0]);
//! # Ok::<(), serde_json::Error>(())
//! ```

use serde::{Deserialize, Serialize};

/// A COCO labels file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Labels {
    /// The labelled images.
    pub images: Vec<Image>,
    /// The categories (label names).
    pub categories: Vec<Category>,
    /// The boxes.
    #[serde(default)]
    pub annotations: Vec<Annotation>,
}

/// One labelled image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// Its id, which annotations refer to.
    pub id: u64,
    /// Its file, relative to the images folder.
    pub file_name: String,
    /// Width in pixels, as the labelling tool saw it (0: not given).
    #[serde(default)]
    pub width: u32,
    /// Height in pixels (0: not given).
    #[serde(default)]
    pub height: u32,
}

/// One category.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Category {
    /// Its id.
    pub id: u64,
    /// Its name.
    pub name: String,
}

/// One box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Annotation {
    /// Its id (0 when the file gives none).
    #[serde(default)]
    pub id: u64,
    /// The image it is in.
    pub image_id: u64,
    /// Its category.
    pub category_id: u64,
    /// `[x, y, width, height]` in pixels, from the image's top-left corner.
    pub bbox: [f64; 4],
    /// 1 for a box that may be counted or not (COCO's crowd regions are ignored in
    /// evaluation; calibration treats them alike: cut by the border, mostly hidden).
    #[serde(default)]
    pub iscrowd: u8,
}

impl Labels {
    /// Parses a COCO JSON document.
    ///
    /// # Errors
    /// serde's, naming the line and column, for a document that is not COCO.
    pub fn from_json(text: &str) -> serde_json::Result<Self> {
        serde_json::from_str(text)
    }
}
