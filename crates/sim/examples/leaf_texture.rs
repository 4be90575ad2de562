//! Writes the procedural leaf textures as binary PPM files: `leaf_texture DIR`.
#![allow(clippy::unwrap_used, missing_docs)]

use fruitcount_sim::render::LeafTexture;
use std::io::Write;

fn main() -> std::io::Result<()> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| ".".into());
    for v in 0..fruitcount_sim::config::TEXTURE_VARIANTS {
        let t = LeafTexture::generate(v);
        let mut f = std::fs::File::create(format!("{dir}/leaf_{v}.ppm"))?;
        write!(f, "P6\n{} {}\n255\n", t.size, t.size)?;
        let bytes: Vec<u8> = t
            .texels
            .iter()
            .flat_map(|c| c.map(|x| (x * 255.0) as u8))
            .collect();
        f.write_all(&bytes)?;
        println!("variant {v}: coverage {:.2}", t.coverage());
    }
    Ok(())
}
