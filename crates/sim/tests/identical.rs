//! Today's pixels, pinned: digests of the leaf textures and of rendered frames of fixed views,
//! so that a faster renderer or texture painter is proven to give the same bytes; and the
//! packet traversal and the tile lists against tracing each ray alone. The digests
//! were taken with the renderer of 2026-12-16 (rays traced one by one, textures painted back to
//! front), before the packet traversal and the front-to-back painter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_sim::camera::{AisleSide, ViewParams};
use fruitcount_sim::config::TEXTURE_VARIANTS;
use fruitcount_sim::render::{Hit, LeafTexture};
use fruitcount_sim::{BedId, Camera, RenderOptions, Renderer, UavPose, World};

/// FNV-1a, 64 bits.
fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The UAV pose of the standard view of `bed` from `side`.
fn bed_view(world: &World, bed: i64, side: AisleSide) -> UavPose {
    Camera::default()
        .bed_view(
            &world.greenhouse,
            BedId::new(bed).unwrap(),
            side,
            &ViewParams::default(),
        )
        .unwrap()
}

#[test]
fn leaf_textures_are_todays() {
    let got: Vec<u64> = (0..TEXTURE_VARIANTS)
        .map(|v| {
            let t = LeafTexture::generate(v);
            fnv(t
                .texels
                .iter()
                .flatten()
                .flat_map(|c| c.to_bits().to_le_bytes()))
        })
        .collect();
    eprintln!("textures {got:x?}");
    assert_eq!(got, TEXTURES.to_vec());
}

#[test]
fn frames_of_fixed_views_are_todays() {
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let mut got = Vec::new();
    for (bed, side) in [
        (14, AisleSide::West),
        (5, AisleSide::East),
        (27, AisleSide::West),
    ] {
        let pose = bed_view(&world, bed, side);
        let wfc = camera.world_from_camera(&pose);
        // The reference traversal gives today's bytes; the renderer's tile lists the same
        // colour and depth, and their own ids (see `tile_lists_give_the_hierarchys_frames`).
        for f in [
            renderer.render_from_single_rays(&wfc, &RenderOptions::default()),
            renderer.render(&pose, &RenderOptions::default()),
        ] {
            got.push([
                fnv(f.rgb.iter().copied()),
                fnv(f.depth.iter().flat_map(|d| d.to_bits().to_le_bytes())),
                fnv(f.ids.iter().flat_map(|d| d.to_le_bytes())),
            ]);
        }
    }
    eprintln!("frames {got:x?}");
    let mut want = Vec::new();
    for (reference, tile_ids) in FRAMES.iter().zip(TILE_IDS) {
        want.push(*reference);
        want.push([reference[0], reference[1], tile_ids]);
    }
    assert_eq!(got, want);
}

/// The views on which the packet traversal is compared with single rays: beds of every row,
/// both aisles, a high and a tilted view, and the propellers on.
fn comparison_views(world: &World) -> Vec<UavPose> {
    let mut poses: Vec<UavPose> = [
        (1, AisleSide::West),
        (5, AisleSide::East),
        (14, AisleSide::West),
        (20, AisleSide::East),
        (27, AisleSide::West),
    ]
    .into_iter()
    .map(|(bed, side)| bed_view(world, bed, side))
    .collect();
    let mut high = poses[2];
    high.position.z += 1.3;
    high.yaw += 0.4;
    poses.push(high);
    poses
}

#[test]
fn packets_of_rays_give_the_single_ray_frames() {
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let options = RenderOptions::default();
    for pose in comparison_views(&world) {
        let wfc = camera.world_from_camera(&pose);
        let a = renderer.render_from_bvh_packets(&wfc, &options);
        let b = renderer.render_from_single_rays(&wfc, &options);
        let depth_same = a
            .depth
            .iter()
            .zip(&b.depth)
            .all(|(x, y)| x.to_bits() == y.to_bits());
        let ids_diff = a.ids.iter().zip(&b.ids).filter(|(x, y)| x != y).count();
        let rgb_diff: Vec<i32> = a
            .rgb
            .iter()
            .zip(&b.rgb)
            .map(|(&x, &y)| i32::from(x) - i32::from(y))
            .filter(|d| *d != 0)
            .collect();
        assert!(
            depth_same && ids_diff == 0 && rgb_diff.is_empty(),
            "{pose:?}: depth same {depth_same}, {ids_diff} ids and {} colour values differ (largest {:?})",
            rgb_diff.len(),
            rgb_diff.iter().map(|d| d.abs()).max()
        );
    }
}

/// The tile lists find the hierarchy's hits: the same depth and colour on every pixel of the
/// six views, in two worlds and through two cameras. A pixel whose ray meets two surfaces at
/// exactly the same `t` may name the other one (the traversals meet them in other orders);
/// that happens on a few pixels, never on a fruit or a plant, so the truth is unchanged.
#[test]
fn tile_lists_give_the_hierarchys_frames() {
    let profile = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/cameras/realsense_d435.toml");
    let d435 = fruitcount_sim::CameraProfile::load(&profile)
        .unwrap()
        .camera();
    for (scenario, camera) in [("eval_4", Camera::default()), ("eval_1", d435)] {
        let world = World::scenario(scenario).unwrap();
        let renderer = Renderer::new(&world, camera.clone());
        let options = RenderOptions::default();
        for pose in comparison_views(&world) {
            let wfc = camera.world_from_camera(&pose);
            let a = renderer.render_from(&wfc, &options);
            let b = renderer.render_from_single_rays(&wfc, &options);
            assert!(
                a.depth
                    .iter()
                    .zip(&b.depth)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "{scenario} {pose:?}: depth differs"
            );
            assert_eq!(a.rgb, b.rgb, "{scenario} {pose:?}: colour differs");
            let named = |c: u32| matches!(Hit::decode(c), Hit::Fruit(_) | Hit::Plant(_));
            let ties: Vec<(u32, u32)> = a
                .ids
                .iter()
                .zip(&b.ids)
                .filter(|(x, y)| x != y)
                .map(|(x, y)| (*x, *y))
                .collect();
            assert!(
                ties.len() * 1000 <= a.ids.len()
                    && !ties.iter().any(|&(x, y)| named(x) || named(y)),
                "{scenario} {pose:?}: {} ids differ: {:?}",
                ties.len(),
                &ties[..ties.len().min(5)]
            );
        }
    }
}

/// The ids of [`FRAMES`]' views through the tile lists (2026-12-18): the third differs on 14
/// pixels of the far bed's end, where a post and the tray it holds are met at the same `t`.
const TILE_IDS: [u64; 3] = [
    0xa458_6b6e_b969_8fa7,
    0x5f99_b3e1_bf62_8b6b,
    0xcb42_3fa0_4ad8_18c9,
];

/// FNV-1a of each variant's texels (f32 bits, little-endian).
const TEXTURES: [u64; 6] = [
    0xfc7c_eb9f_62d6_28db,
    0xd4c8_ae2d_120d_c4c6,
    0xd81f_e388_9976_7f68,
    0x7a0d_3067_14b9_ac72,
    0x102e_cc98_92bc_37af,
    0x3f89_05be_6474_c1a1,
];

/// FNV-1a of the colour bytes, the depth (f32 bits) and the hit codes of each view.
const FRAMES: [[u64; 3]; 3] = [
    [
        0x8d98_40eb_daa6_f74a,
        0x5a25_981d_f0b5_3d34,
        0xa458_6b6e_b969_8fa7,
    ],
    [
        0x14f3_6fec_5641_56e8,
        0xa5e0_0dfb_c398_731e,
        0x5f99_b3e1_bf62_8b6b,
    ],
    [
        0x3fdd_d29f_1142_841f,
        0x3d78_8733_1a7f_32b2,
        0x202e_0b4d_523e_8e99,
    ],
];
