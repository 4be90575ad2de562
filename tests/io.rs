//! Frame files for `count`: colour PNG/JPEG, depth .npy, 16-bit PNG millimetres and 8-bit PNG
//! whole metres, and their errors.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use fruitcount::io::{read_depth, read_rgb, write_npy_f32};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("fruitcount-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn depth_encodings_agree() {
    let (w, h) = (5u32, 3u32);
    let mm: Vec<u16> = (0..w * h)
        .map(|i| if i == 4 { 0 } else { 1000 + 250 * i as u16 })
        .collect();
    let png16 = tmp("d16.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, mm.clone())
        .unwrap()
        .save(&png16)
        .unwrap();
    let d = read_depth(&png16).unwrap();
    assert_eq!((d.width, d.height), (5, 3));
    for (got, &mm) in d.depth_m.iter().zip(&mm) {
        if mm == 0 {
            assert!(got.is_nan(), "0 mm is no return");
        } else {
            assert!((got - f32::from(mm) / 1000.0).abs() < 1e-6);
        }
    }
    let png8 = tmp("d8.png");
    image::GrayImage::from_raw(w, h, (0..15).map(|i| (i % 4) as u8).collect())
        .unwrap()
        .save(&png8)
        .unwrap();
    let d8 = read_depth(&png8).unwrap();
    assert!(d8.depth_m[0].is_nan() && d8.depth_m[1] == 1.0 && d8.depth_m[3] == 3.0);
    let npy = tmp("d.npy");
    write_npy_f32(&npy, &d.depth_m, 3, 5).unwrap();
    let back = read_depth(&npy).unwrap();
    assert_eq!(back.depth_m.len(), 15);
    assert!(
        back.depth_m
            .iter()
            .zip(&d.depth_m)
            .all(|(a, b)| a == b || (a.is_nan() && b.is_nan()))
    );
}

#[test]
fn colour_png_and_jpeg() {
    let img = image::RgbImage::from_fn(8, 4, |x, y| image::Rgb([x as u8 * 30, y as u8 * 60, 200]));
    let png = tmp("c.png");
    img.save(&png).unwrap();
    let c = read_rgb(&png).unwrap();
    assert_eq!((c.width, c.height), (8, 4));
    assert_eq!(&c.rgb[..3], &[0, 0, 200]);
    let jpg = tmp("c.jpg");
    image::DynamicImage::ImageRgb8(img).save(&jpg).unwrap();
    let j = read_rgb(&jpg).unwrap();
    assert_eq!((j.width, j.height), (8, 4));
    // RGBA is converted to RGB.
    let rgba = tmp("c4.png");
    image::RgbaImage::from_pixel(2, 2, image::Rgba([1, 2, 3, 4]))
        .save(&rgba)
        .unwrap();
    assert_eq!(read_rgb(&rgba).unwrap().rgb, [1, 2, 3].repeat(4));
}

#[test]
fn unreadable_files_are_clear_errors() {
    let e = read_depth(&tmp("missing.npy")).unwrap_err().to_string();
    assert!(e.starts_with("cannot read"), "{e}");
    let junk = tmp("junk.bin");
    std::fs::write(&junk, b"hello").unwrap();
    assert!(
        read_depth(&junk)
            .unwrap_err()
            .to_string()
            .contains("expected .npy")
    );
    assert!(
        read_rgb(&junk)
            .unwrap_err()
            .to_string()
            .contains("not a readable PNG or JPEG")
    );
    let rgb = tmp("rgb.png");
    image::RgbImage::new(2, 2).save(&rgb).unwrap();
    assert!(
        read_depth(&rgb)
            .unwrap_err()
            .to_string()
            .contains("single-channel grey")
    );
}
